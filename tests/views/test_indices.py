"""Point indices people can read: on the hexapod's top view (18 legs' worth of points
on a few pixels each) no two index labels overlap, each sits beside its own point, and
the picture says how many it left out."""

from __future__ import annotations

import numpy as np

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.views.projection import View
from app.views.render import LABEL_CHAR, LABEL_HEIGHT, drawing, render_svg


def boxes(labels) -> np.ndarray:
    """(N, 4) x0 y0 x1 y1 of each label's text, from its baseline start (x, y)."""
    return np.array([(x, y - LABEL_HEIGHT + 2, x + LABEL_CHAR * len(t), y + 1)
                     for x, y, t in labels])


def test_indices_on_the_hexapods_top_view_never_cover_one_another():
    hexapod = load_assembly(ROBOTS_DIR / "hexapod.json")
    d = drawing(hexapod, view=View("top"), point_indices=True)
    assert len(d.labels) > 20
    b = boxes(d.labels)
    over = ((b[:, None, 0] < b[None, :, 2]) & (b[None, :, 0] < b[:, None, 2])
            & (b[:, None, 1] < b[None, :, 3]) & (b[None, :, 1] < b[:, None, 3]))
    np.fill_diagonal(over, False)
    assert not over.any()
    # each label within a few pixels of a drawn point (beside its own, not piled up)
    label_xy = np.array([(x, y) for x, y, _ in d.labels])
    gaps = np.linalg.norm(label_xy[:, None] - d.dots[None], axis=2).min(axis=1)
    assert gaps.max() < LABEL_CHAR * 3 + LABEL_HEIGHT + 8
    total = sum(len(hexapod.shapes[lb.shape].points) for lb in hexapod.limbs)
    left_out = total - len(d.labels)
    assert left_out > 0 and d.note == f"{left_out} indices left out where they would cover others"
    assert d.note in render_svg(hexapod, view=View("top"), point_indices=True)
