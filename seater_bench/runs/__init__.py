"""Many runs: the sweep (cache, resume, failure isolation), its executors (local pool, Dask), the
transports a run goes through (in-process; ros plugs in), the results store, run statuses,
provenance (versions, code hash) and the machine's state."""
