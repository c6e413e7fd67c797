"""``python -m swarmnav``: the command line."""

from .cli import main

main()
