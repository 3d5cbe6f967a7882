"""Showing the simulation: the native viewer, the offscreen renderer and video files."""
