"""Fabrication stage: beams, torsion-free nodes and glass panels from an scmc-mesh.

The gridshell model (:mod:`fabrication.gridshell`) is written by :mod:`fabrication.writers`
and nested onto stock glass by :mod:`fabrication.nesting`; :mod:`fabrication.cli` is the
``scmc-fab`` command line over both packages.
"""
