"""Commands that run and summarise many runs (registered on :data:`swarmnav.cli.app`)."""
