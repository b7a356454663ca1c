"""synergy_store: the SQL store of the job service (jobs, outputs, blobs) and its settings.

It imports nothing of the science core but the parameter models and result types, so the
API can use it without pulling in torch or mujoco.
"""
