"""Replay: the model driven open loop by a log's inputs, each subsystem on its measured boundary, and the
log's test conditions applied to the vehicle."""
