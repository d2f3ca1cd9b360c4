"""The fabrication stage's sub-commands of ``scmc-fab`` (``export``, ``nest``, ``analyse``,
``sweep``) and its check (``check --beam-height``), registered with the core's command line
(:mod:`scmc.cli`) as package entry points (see ``pyproject.toml``)."""
