"""Rerun layouts (installed as impactlog.blueprints): functions that return a blueprint and log nothing."""
