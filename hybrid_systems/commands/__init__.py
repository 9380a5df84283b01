"""The handlers of the ``hybrid-sim`` commands, one module per group of commands of
about the same import weight; each imports what it needs at module level.

``hybrid_systems.cli`` holds the parser and imports the one module the command
given needs (its ``_COMMANDS`` table), so that ``list`` reads YAML only and
``validate`` loads no SciPy, matplotlib or pandas (tests/test_cli_imports.py):

- ``common``: the exit codes and the output folder check (light);
- ``listing``: ``list`` (YAML only);
- ``scenario``: ``validate``, ``diagram``, ``identify`` and the scenario loading the
  others share (Drake, the schema and the part kinds);
- ``run``: ``run`` (the runner: + pandas, tqdm);
- ``analysis``: ``analyze``, ``design`` (+ SciPy, matplotlib);
- ``sweep``: ``sweep``; ``robustness``: ``robustness`` (+ SciPy); ``tune``: ``tune``;
- ``fmus``: ``build-fmus``, ``export-ssp``, ``export-controller`` (+ fmpy).
"""
