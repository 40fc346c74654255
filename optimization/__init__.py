"""Planning, design and identification programs built on drake_hand (see issue tracker)."""
