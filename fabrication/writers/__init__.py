"""One writer module per output format, each over the gridshell model."""
