"""What several integration tests share beyond the harness (:mod:`ebf_identifier.graph.harness`,
which gives domains, processes, the in-process node and the waiting): the repository's
root, a recorded run, messages compared field by field, an envelope the plant leaves."""

import pathlib

REPO = pathlib.Path(__file__).resolve().parents[2]


def recorded_run(out_root, domain: int, scenario: str = 'spring_stiffness_step'):
    """A real recorded run of ``scenario`` on its own domain (RunResult with .bag, .results)."""
    from ebf_identifier.graph.orchestrate import run_scenario
    return run_scenario(scenario, mode='fast', out_root=out_root, domain_id=domain,
                        echo=lambda *a: None)


def message_fields(msg) -> dict:
    """Every field of a message, arrays as their bytes: equal dicts are bit-for-bit equal."""
    import array
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            out[name] = message_fields(value)
        elif isinstance(value, array.array):
            out[name] = (value.typecode, value.tobytes())
        else:
            out[name] = value
    return out


def envelope_left_for_good(X, window: int = 8) -> tuple:
    """An ``identifier.limits.x_max`` that states ``X`` (samples x n) leave from a point on,
    to the last sample, and those samples' indices: one state's limit lies between its
    early peak and its late floor, the others' far above. Asserts that the stretch is a
    trailing one, at least ten flow-control windows long. Returns ``(x_max as a list,
    indices as an array)``."""
    import numpy as np
    A = np.abs(np.asarray(X, dtype=float))
    head, tail = len(A) // 4, len(A) // 2
    j = int(np.argmax(A[tail:].min(axis=0) / A[:head].max(axis=0)))
    x_max = 10 * A.max(axis=0) + 1.0
    x_max[j] = 0.5 * (A[:head, j].max() + A[tail:, j].min())
    bad = np.flatnonzero(A[:, j] > x_max[j])
    assert len(bad) >= 10 * window and np.array_equal(bad, np.arange(bad[0], len(A))), bad
    return [float(v) for v in x_max], bad
