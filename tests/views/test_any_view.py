"""Every view a request may ask for draws: an eye anywhere (inside the robot, with the
world origin behind it, at 1e-231 m from it), any turn, and the picture has finite
coordinates only, as SVG and as PNG (schemathesis found a 500 here: an axis letter
placed from an origin behind the eye)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.views.projection import View
from app.views.render import drawing, png_from_drawing, render_svg

PUMA = load_assembly(ROBOTS_DIR / "puma.json")


def finite(d) -> bool:
    parts = [d.segments, d.dots, d.rings, np.array([xy for *xy, _ in d.labels] or [[0, 0]]),
             np.array([(x, y) for x, y, _, _ in d.axis_labels] or [[0, 0]])]
    if d.scale_bar is not None:
        parts.append(np.array(d.scale_bar[:3]))
    return all(np.isfinite(np.asarray(p, dtype=float)).all() for p in parts)


def test_an_eye_with_the_origin_behind_it_draws_without_the_axis_letters():
    # (the request schemathesis sent: distance 2.5e-231 m, azimuth 4850.9°, elevation 3805.5°)
    view = View("perspective", distance=2.5097803336827242e-231,
                azimuth=math.radians(4850.901209620562), elevation=math.radians(3805.4828324609934))
    d = drawing(PUMA, view=view, grid=False)
    assert finite(d) and d.axis_labels == ()
    assert png_from_drawing(d).startswith(b"\x89PNG")
    assert "nan" not in render_svg(PUMA, view=view, grid=False).lower()


@settings(max_examples=60, deadline=None)
@given(distance=st.floats(1e-300, 1e4), azimuth=st.floats(-1e4, 1e4),
       elevation=st.floats(-1e4, 1e4), indices=st.booleans())
def test_any_perspective_draws_finite_coordinates(distance, azimuth, elevation, indices):
    view = View("perspective", distance=distance, azimuth=math.radians(azimuth),
                elevation=math.radians(elevation))
    d = drawing(PUMA, view=view, width=160, height=120, point_indices=indices)
    assert finite(d)
    png_from_drawing(d)
