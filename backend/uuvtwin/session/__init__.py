"""Sessions: a source of frames, its clock, its recorder and its watchers."""
