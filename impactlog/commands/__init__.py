"""Sub-commands of the ``impactlog`` CLI: thin functions over the library."""
