"""Recorded frames: where they are stored (memory or HDF5), and the swarm metrics
computed on them."""
