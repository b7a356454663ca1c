"""synergy-client: the synergy job service from Python, typed, safe to retry, with the
science's arrays as numpy. Depends only on httpx, pydantic and numpy.

    from synergy_client import Client
    client = Client("http://127.0.0.1:8000")
    job = client.wait(client.submit("train", {"shipped": True}).id)
    print(client.policy(job).steps)
"""

__version__ = "0.1.0"

from .aio import AsyncClient  # noqa: E402
from .client import Client  # noqa: E402
from .errors import (  # noqa: E402
    ApiError,
    Conflict,
    Forbidden,
    InvalidRequest,
    JobCancelled,
    JobError,
    JobFailed,
    NotFound,
    NoWorkerWarning,
    ServerError,
    SynergyError,
    Unauthorized,
    WaitTimeout,
)
from .models import Body, BodyDeclaration, BodyPage, BodySummary, ChildJob, Job, JobPage, JobSummary, Link, OutputLink, SeriesItem, SeriesPage, Worker, WorkerList  # noqa: E402
from .results import (  # noqa: E402
    Evaluation,
    Experiment,
    Figure,
    Generalization,
    MeanStd,
    Paper,
    PaperRow,
    Policy,
    Selection,
    Sweep,
    SweepCell,
    Synergies,
    SynergySet,
    Table3Row,
)
from .retry import Retry  # noqa: E402

__all__ = [
    "ApiError",
    "AsyncClient",
    "Body",
    "BodyDeclaration",
    "BodyPage",
    "BodySummary",
    "ChildJob",
    "Client",
    "Conflict",
    "Evaluation",
    "Experiment",
    "Selection",
    "Figure",
    "Forbidden",
    "Generalization",
    "InvalidRequest",
    "Job",
    "JobCancelled",
    "JobError",
    "JobFailed",
    "JobPage",
    "JobSummary",
    "Link",
    "MeanStd",
    "NoWorkerWarning",
    "NotFound",
    "OutputLink",
    "Paper",
    "PaperRow",
    "Policy",
    "Retry",
    "SeriesItem",
    "SeriesPage",
    "ServerError",
    "Sweep",
    "SweepCell",
    "Synergies",
    "SynergyError",
    "SynergySet",
    "Table3Row",
    "Unauthorized",
    "WaitTimeout",
    "Worker",
    "WorkerList",
]
