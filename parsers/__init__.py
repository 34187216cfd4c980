"""Parsers: every log and motion format into the store, and back out (installed as impactlog.parsers)."""
