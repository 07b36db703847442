"""The ``fuzzy-hdc`` command-line tool."""
