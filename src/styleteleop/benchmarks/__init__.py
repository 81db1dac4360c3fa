"""Benchmarks behind ``styleteleop bench ...``: reliability and performance, not timed tests."""
