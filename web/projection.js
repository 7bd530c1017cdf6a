// Projections of world points, exactly as docs/conventions.md ("Projections")
// and app/views/projection.py: the view turns the world, p_view = Rx(elevation) · Rz(azimuth) · p,
// then front plots (x, z), side (y, z), top (x, y), and perspective from distance r
// plots (x / (y + r), z / (y + r)) with the eye at y = -r looking along +y; a point with
// y + r <= NEAR is behind the eye: visible false, coordinates NaN. Angles in radians.

export const NEAR = 1e-9;
export const VIEWS = ["front", "side", "top", "perspective"];

/** The 3x3 turn of a view, row-major: Rx(elevation) · Rz(azimuth). */
export function rotation(view) {
  const ca = Math.cos(view.azimuth), sa = Math.sin(view.azimuth);
  const ce = Math.cos(view.elevation), se = Math.sin(view.elevation);
  // Rz(a) = [[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]]; Rx(e) = [[1, 0, 0], [0, ce, -se], [0, se, ce]].
  return [
    ca, -sa, 0,
    ce * sa, ce * ca, -se,
    se * sa, se * ca, ce,
  ];
}

/**
 * Project points given flat [x0, y0, z0, x1, ...] (length 3N).
 * Returns {xy: Float64Array(2N), visible: Uint8Array(N)}.
 */
export function project(points, view) {
  const R = rotation(view);
  const n = Math.floor(points.length / 3);
  const xy = new Float64Array(2 * n);
  const visible = new Uint8Array(n);
  for (let i = 0; i < n; i++) {
    const px = points[3 * i], py = points[3 * i + 1], pz = points[3 * i + 2];
    const x = R[0] * px + R[1] * py + R[2] * pz;
    const y = R[3] * px + R[4] * py + R[5] * pz;
    const z = R[6] * px + R[7] * py + R[8] * pz;
    let u, v, seen = 1;
    if (view.kind === "front") { u = x; v = z; }
    else if (view.kind === "side") { u = y; v = z; }
    else if (view.kind === "top") { u = x; v = y; }
    else {
      const w = y + view.distance;
      if (w > NEAR) { u = x / w; v = z / w; } else { u = NaN; v = NaN; seen = 0; }
    }
    xy[2 * i] = u; xy[2 * i + 1] = v; visible[i] = seen;
  }
  return { xy, visible };
}
