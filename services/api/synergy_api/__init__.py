"""synergy_api: the HTTP front of the job service (FastAPI).

Nothing here imports torch or mujoco: the API validates with the core's parameter models,
writes rows through the store and enqueues by task name.
"""
