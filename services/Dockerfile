# One image for the api, the worker(s) and the one-shot migrate service of
# docker-compose.yml; the command picks the role (synergy serve | worker | db upgrade).
# Build from the repository root: docker build -f services/Dockerfile .
FROM python:3.11.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    # OpenBLAS's idle threads spin on the cores MuJoCo's rollout threads need.
    OPENBLAS_NUM_THREADS=1 \
    MUJOCO_GL=egl \
    SYNERGY_DATA_DIR=/data

RUN apt-get update \
    && apt-get install -y --no-install-recommends libgl1 libegl1 libglib2.0-0 \
    && rm -rf /var/lib/apt/lists/*

# The CPU build of torch first: the default index would pull a multi-GB CUDA build.
RUN pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu

WORKDIR /app
# Everything else exactly as the lock pins it, each file checked against its sha256.
COPY requirements.lock ./
RUN pip install --require-hashes --no-deps -r requirements.lock
COPY pyproject.toml ./
COPY cli ./cli
COPY shared ./shared
COPY services ./services
COPY migrations ./migrations
COPY assets ./assets
# Not editable: the MJCF, the shipped policies and the migrations are package data.
RUN pip install . --no-deps && rm -rf /app/*

RUN useradd --create-home --uid 10001 synergy && mkdir -p /data && chown synergy /data
USER synergy
VOLUME ["/data"]
EXPOSE 8000
CMD ["synergy", "serve", "--host", "0.0.0.0", "--port", "8000"]
