"""Metrics shared by runs, benches and reports (DESIGN.md, "Metrics"), as pure functions."""
