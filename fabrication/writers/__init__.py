"""One module per output format, each over the gridshell model; writers never import each other."""
