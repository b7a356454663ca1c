"""synergy_worker: Celery tasks that claim a job in the store, call synergy_core and write
the outputs back. Science imports happen inside the step functions, not at import."""
