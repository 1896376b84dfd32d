"""Topic names of the node graph (one place; nodes, recorder and tests import them).

The constants are the names in the root namespace, as bags, tests and the command line see
them. The nodes create their publishers and subscriptions under :func:`relative` names, so
that a node started in a namespace (``--ros-args -r __ns:=/fleet/p1``) publishes
``/fleet/p1/ebf/plant/sample`` and so on (:func:`in_namespace`); in the root namespace the
two are the same. ``/diagnostics`` stays absolute, as ROS tools expect it: each status names
its node with the namespace.
"""

SAMPLE = '/ebf/plant/sample'
DESCRIPTION = '/ebf/plant/description'
STATUS = '/ebf/plant/status'
ESTIMATE = '/ebf/identifier/estimate'
#: the last estimate the plant simulator received, latched, for a restarted identifier
RESUME = '/ebf/identifier/resume'
DIAGNOSTICS = '/diagnostics'
#: the identifiability monitor's reports (lower rate than the estimates)
IDENTIFIABILITY = '/ebf/identifier/identifiability'
#: each rejected sample of the current run (SampleRejection): the flow control's
#: acknowledgement of a sample that has no estimate
REJECTED = '/ebf/identifier/rejected'

#: What the recorder records by default.
RECORDED = (SAMPLE, DESCRIPTION, STATUS, ESTIMATE, DIAGNOSTICS, IDENTIFIABILITY)
#: The topics of one plant/identifier pair, which follow the nodes' namespace.
NAMESPACED = (SAMPLE, DESCRIPTION, STATUS, ESTIMATE, RESUME, IDENTIFIABILITY, REJECTED)


def relative(name: str) -> str:
    """The name a node creates ``name`` under: relative for :data:`NAMESPACED`, so that the
    node's namespace applies; ``/diagnostics`` as it is."""
    return name.lstrip('/') if name in NAMESPACED else name


def in_namespace(name: str, namespace: str) -> str:
    """The full name of ``name`` for nodes in ``namespace`` (``'/fleet/p1'``; ``''`` or
    ``'/'``: the root namespace, ``name`` itself)."""
    if name not in NAMESPACED or namespace in ('', '/'):
        return name
    return namespace.rstrip('/') + name
