"""The vocabulary the runner and the stages share, and nothing else: the two errors that end a run with
exit code 2, the raw files of a dataset as the runner hands them to ``ingest``, and what a stage may ask
of the runner while it works (``StageContext``).

Both ``pipeline`` (the runner) and ``stages`` (the science) import this package; neither imports the other
(``stages.graph``, the declaration of the graph, is the one module that names the runner's spec types).
It imports only the standard library.
"""
