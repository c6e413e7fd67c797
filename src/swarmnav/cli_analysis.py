"""Commands that look at a saved run (registered on :data:`swarmnav.cli.app`)."""
