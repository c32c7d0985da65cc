"""reports.drawing: figures drawn in worker processes are the same bytes as drawn here, placed in queue order;
a failing job goes to its on_error, or propagates."""
import numpy as np
import pytest

from flexflock_base.errors import InvalidArgument
from reports import figures as F
from reports.drawing import DrawingOptions, FigureQueue


def _queue_series(opts, n=6):
    q, out = FigureQueue(opts), []
    t = np.linspace(0.0, 1.0, 11)
    for k in range(n):
        q.add(F.series_figure, f"s{k}", f"series {k}", {"t": t, "V": (k + 1) * np.exp(-t)}, place=out.append)
    assert len(q) == n
    q.draw()
    assert len(q) == 0
    return out


@pytest.mark.slow
def test_workers_draw_the_same_figures_in_queue_order():
    serial = _queue_series(DrawingOptions(workers=1))
    pooled = _queue_series(DrawingOptions(workers=2, min_jobs=2))
    assert [f.name for f in pooled] == [f"s{k}" for k in range(6)]
    assert [(f.svg, f.pdf) for f in pooled] == [(f.svg, f.pdf) for f in serial]


@pytest.mark.parametrize("opts", [DrawingOptions(workers=1), DrawingOptions(workers=2, min_jobs=1)])
def test_a_failing_job_goes_to_on_error_or_propagates(opts):
    q, placed, errors = FigureQueue(opts), [], []
    q.add(F.v_figure, "v", "V", np.linspace(0, 1, 5), np.ones(5), [], place=placed.append)
    # a curve figure without a y-label is a drawing error (InvalidArgument)
    q.add(F.curves_figure, "c", "c", [("a", np.arange(3.0), np.arange(3.0), None)], place=placed.append,
          on_error=errors.append)
    q.draw()
    assert [f.name for f in placed] == ["v"] and isinstance(errors[0], InvalidArgument)
    q.add(F.curves_figure, "c", "c", [("a", np.arange(3.0), np.arange(3.0), None)], place=placed.append)
    with pytest.raises(InvalidArgument):
        q.draw()


@pytest.mark.slow
def test_a_warmed_queue_draws_the_same_figures_and_stops_its_workers():
    """``warm()`` starts the workers before any job is queued (a queue below ``min_jobs`` then still uses
    them); the figures are the same bytes, and the workers are gone after ``draw()`` or ``close()``."""
    serial = _queue_series(DrawingOptions(workers=1), n=3)
    q, out = FigureQueue(DrawingOptions(workers=2, min_jobs=100)), []
    q.warm()
    pool = q._pool
    assert pool is not None
    t = np.linspace(0.0, 1.0, 11)
    for k in range(3):
        q.add(F.series_figure, f"s{k}", f"series {k}", {"t": t, "V": (k + 1) * np.exp(-t)}, place=out.append)
    q.draw()
    assert [(f.svg, f.pdf) for f in out] == [(f.svg, f.pdf) for f in serial]
    assert q._pool is None
    with pytest.raises(RuntimeError):   # a shut-down executor refuses work
        pool.submit(int)
    idle = FigureQueue(DrawingOptions(workers=2))
    idle.warm()
    idle.close()
    assert idle._pool is None
