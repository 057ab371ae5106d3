"""Transforms that write a new dataset from a landed one, never touching the source."""
