"""Gains from data: the tuner (``tune``) and grid sweeps (``sweep``), in-process or on Dask.

The pieces, each in its module:

- :mod:`.problem`: a :class:`~.problem.Problem` is everything one evaluation needs and
  nothing else -- a scenario's flat parameters, the samples (from a simulated scenario or a
  bag), the window the identifier runs over, the part that is scored, the objective and the
  local Jacobian along the true trajectory when the data came from a simulator. It is plain
  data (dicts and arrays), so it pickles to a Dask worker.
- :mod:`.batch`: :func:`~.batch.evaluate_batch` evaluates a list of gain sets (members) on a
  problem. It is the one place where gain sets are run: all members of a batch as one
  :class:`~ebf_identifier.core.ensemble.Ensemble` (each member bit for bit its single
  estimator, the path of ``offline``), or single estimators where the ensemble does not
  apply.
- :mod:`.objectives`: the scores of one member's history (free-run error, identification
  error, coefficient error against the Jacobian, the divergence and drift penalty).
- :mod:`.search`: the log-scale gain space and CMA-ES (the ``cma`` package): ask, evaluate
  one batch, tell.
- :mod:`.runners`: where batches run: :class:`~.runners.InProcess` or
  :class:`~.runners.DaskRunner` (``--scheduler tcp://HOST:8786``); a task is one whole batch.
- :mod:`.output`: the scenario fragment, the report (markdown and figures).
"""
