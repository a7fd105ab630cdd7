"""Worker processes: a draw that never returns is killed and answered; the pool goes on."""

from __future__ import annotations

from conftest import REFERENCES, reference
from grader import Settings, decode_source
from grader.grading.pool import GradeJob, WorkerPool


def test_killed_worker_is_replaced_and_the_job_answered():
    # Two nested loops: even with llvmpipe's cap of 65,535 iterations per loop, one draw takes hours.
    hang = reference(1).replace(
        "fcolor = Ambient()",
        "float acc = 0.0;\n"
        "    for (int i = 0; i >= 0; i++) for (int j = 0; j >= 0; j++) acc += sin(acc + normal.x);\n"
        "    fcolor = vec3(acc) + Ambient()",
    )
    settings = Settings(time_limit_s=2.0)
    looping = GradeJob(decode_source(hang.encode()), (1,))
    good = GradeJob(decode_source((REFERENCES / "ex1.vert").read_bytes()), (1,))
    with WorkerPool(settings, jobs=1, kill_grace_s=0.2) as pool:
        timed_out = pool.grade(looping)
        after = pool.grade(good)
    assert timed_out.status == "timeout" and timed_out.score == 0
    assert all(e.status == "timeout" and e.checks for e in timed_out.exercises)
    assert after.status == "graded"
