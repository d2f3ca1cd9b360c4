"""Structural analysis of the gridshell: a 3-D frame of the beams, loaded by steel, glass and snow.

:mod:`.model` holds the frame (rigid nodes, Timoshenko beam elements, supports as linear
constraints), :mod:`.sections` the rectangular sections and the steel, :mod:`.engine` solves it
with pyfe3d and :mod:`.reference` with an independent scipy assembly that checks the engine.
"""
