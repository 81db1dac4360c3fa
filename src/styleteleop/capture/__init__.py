"""Capture stage: operator frames from recordings, clips and (later) live cameras."""
