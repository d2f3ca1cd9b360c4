"""Structural analysis of the gridshell: a 3-D frame of the beams, loaded by steel, glass and snow.

Pipeline: :mod:`.gridshell` builds the frame of an S-CMC mesh (nodes at mid-height of the
node axes, beam planes, h / t·h sections, supports, mirror planes) and its loads,
:mod:`.exported` reads the sizes and masses of an export instead; :mod:`.model` holds the frame
(rigid nodes, supports as linear constraints), :mod:`.sections` the rectangular sections and
the steel; :mod:`.engine` solves it with pyfe3d and :mod:`.reference` with an independent scipy
assembly that checks the engine; :mod:`.run` combines the cases (EN 1990) and checks the
members; :mod:`.study` runs one analysis and :mod:`.outputs` writes its files.
"""
