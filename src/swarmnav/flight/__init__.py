"""Flying the swarm on simulated quadrotors (the optional extra ``swarmnav[flight]``).

Above the engine (it flies :class:`swarmnav.engine.bank.FollowerBank`'s commands, and measures
with the engine's monitors and its ideal run) and below the studies (a sweep or an envelope
may fly on it).
"""
