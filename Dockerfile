# The grading service in a container: Debian slim, Mesa's EGL with llvmpipe (software GL, no GPU
# needed), the grader installed by the same set-up script as the README's (scripts/setup.sh) with
# the PostgreSQL driver (replicas share their batch jobs through PostgreSQL: docs/scaling.md), and
# `grader serve` running as a non-root user.
#
#   docker build -t glsl-grader .
#   docker run --rm -p 8000:8000 glsl-grader
#
# On a host with an NVIDIA GPU, GL can run on the GPU through NVIDIA's EGL instead of llvmpipe:
#   - run with the NVIDIA Container Toolkit and the graphics capability, which mounts the
#     driver's libEGL_nvidia.so into the container:
#       docker run --rm --gpus all -e NVIDIA_DRIVER_CAPABILITIES=graphics,utility -p 8000:8000 glsl-grader
#   - glvnd picks the EGL vendor from /usr/share/glvnd/egl_vendor.d/: the toolkit mounts
#     10_nvidia.json there on most set-ups; where it does not, mount the host's file:
#       -v /usr/share/glvnd/egl_vendor.d/10_nvidia.json:/usr/share/glvnd/egl_vendor.d/10_nvidia.json:ro
#     ({"file_format_version": "1.0.0", "ICD": {"library_path": "libEGL_nvidia.so.0"}}).
#     Mesa's 50_mesa.json stays as the fallback: without the NVIDIA files the service still runs,
#     on llvmpipe.
#   - `grader selftest` inside the container prints the GL_RENDERER in use and checks that grading
#     on that driver gives the reference results (a GPU's output is not llvmpipe's to the last bit).
FROM python:3.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    MESA_SHADER_CACHE_DIR=/tmp/mesa-shader-cache \
    NVIDIA_DRIVER_CAPABILITIES=graphics,utility

WORKDIR /app
# What the grader needs at run time (the same files as the Gradescope bundle's), then the
# README's set-up: apt installs libegl1 libegl-mesa0 libgl1-mesa-dri, pip the package and the
# PostgreSQL driver (psycopg) into .venv.
COPY pyproject.toml setup.py README.md ./
COPY scripts/setup.sh scripts/setup.sh
COPY grader grader
COPY scenes scenes
COPY reference_shaders reference_shaders
COPY examples examples
RUN bash scripts/setup.sh --runtime --postgres \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin grader \
    && mkdir -p /app/.cache /var/lib/grader \
    && chown grader:grader /app/.cache /var/lib/grader

USER 10001:10001
ENV PATH=/app/.venv/bin:$PATH \
    GRADER_DATA_DIR=/var/lib/grader
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s \
    CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4)"]
CMD ["grader", "serve", "--host", "0.0.0.0", "--port", "8000"]
