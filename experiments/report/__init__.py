"""``binpick report``: run the README's experiments and benchmarks, keep their figures in
``docs/report.json`` with where they came from, and generate the README's figures table from it.

- ``figures.py``: the registry, one ``FigureSpec`` per README row (command, sizes, what to read from
  the JSON the command writes) and the one function that hashes a figure's configuration;
- ``table.py``: the README table from ``docs/report.json``, stale marks, the check;
- ``cli.py``: the command (run, list, check, render) and the plots.
"""
