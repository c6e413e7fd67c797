"""Scenarios: the file schema, scenario files, swarm tables, random swarms and
leader paths, the built-ins."""
