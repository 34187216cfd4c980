"""Generated model files of the shipped humanoid (package data)."""
