"""The paper's method, one module per section of docs/method.md.

- :mod:`.parameters`: followers, the gains of eq. 9 and the leader bound of eq. 2;
- :mod:`.law` (plain Python) and :mod:`.law_compiled` (Numba): the control law, eqs. 3-8;
- :mod:`.selection` (plain NumPy) and :mod:`.selection_compiled` (Numba): target selection;
- :mod:`.guarantees`: the guarantees, their rules, order and tolerance;
- :mod:`.connectivity`: leader semi-connectivity of the sensing graph;
- :mod:`.leader`: leader paths;
- :mod:`.placement`: Assumption 1, checked and generated;
- :mod:`.controller`: the per-robot controller.
"""
