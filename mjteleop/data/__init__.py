"""Demonstrations: the HDF5 layout, the session recorder, replay, inspection and image export."""
