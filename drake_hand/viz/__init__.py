"""Pictures: Meshcat recordings and the Drake system diagram."""
