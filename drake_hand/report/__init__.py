"""The study report: `document` renders blocks to Markdown and HTML, `study` assembles the parts."""
