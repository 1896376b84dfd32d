"""Running a node graph: the one graph runner (``runner``: ``run`` is one member, ``run
--fleet N`` N members, with one recorder and one monitor), its faces (``orchestrate``,
``fleet``), the node processes and their signals, the nodes' environment, roles across
hosts, the live view, and the harness the tests and benchmarks put nodes on a graph with.

Layer 4: imports the nodes and every layer below them; never an offline tool or a study
(docs/architecture.md).
"""
