"""Running a node graph: the orchestration of ``run`` (one member or a fleet), the node
processes and their signals, roles across hosts, the live view.

Layer 4: imports the nodes and every layer below them; never an offline tool or a study
(docs/architecture.md).
"""
