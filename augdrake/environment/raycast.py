"""Ray casting against the seafloor triangle meshes that SceneGraph holds (the altimeter's and
the DVL's beams), in plain Python arithmetic that numba compiles unchanged.

A tile mesh (``augdrake.environment.tiles.mesh_surface``) is a grid surface: node (i, j) sits
at ``(x[j], y[i], z[i, j])`` (ENU, the coordinates its OBJ file gives SceneGraph) and every cell
with four finite corners is two triangles, ``(a, b, d)`` and ``(a, d, c)`` with a = (i, j),
b = (i, j + 1), c = (i + 1, j), d = (i + 1, j + 1). Because x depends on the column only and y
on the row only, the triangles of a cell project exactly onto the rectangle
``[x[j], x[j + 1]] x [y[i], y[i + 1]]``. A beam therefore walks the cells its horizontal track
crosses (a 2-D DDA over that rectilinear grid, stepping at the written node coordinates, so no
triangle is ever missed or visited out of order) and tests only their two triangles: a ping
costs O(cells crossed), not O(triangles), and the first cell with a hit holds the nearest hit.

Several meshes (the registered chunks under a footprint) are packed into one float array and
one int table (``pack_surfaces``); a beam's range is the nearest hit over all of them, as a
renderer sees the union of the registered geometry.

Everything below ``pack_surfaces`` is numba-compilable as written (loops, ``math`` and float
arrays only): ``kernels()`` returns the compiled functions through
``augdrake.physics.compiled.compile_module`` (same source, on-disk cache,
``AUGDRAKE_COMPILED=0`` for the Python path), and the tests check both paths equal.
"""

from __future__ import annotations

import math

import numpy as np

# Barycentric slack of the triangle test: a hit on the edge shared by two triangles (or two
# cells) must be found by at least one of them despite rounding (~1e-16 relative here).
EDGE_EPS = 1e-12
# A cell is skipped when the beam stays above (or below) all four corners over the cell by more
# than this (m): far above any rounding of the coordinates (~1e-12 m), far below a mesh's 1 mm.
CULL_EPS = 1e-9
NO_HIT = 1e300

HDR_COLS = 3   # per packed mesh: rows H, columns W, offset of its block in the float array


def pack_surfaces(surfaces):
    """(hdr [n, 3] int64, data float64) for the kernels: per mesh a block
    ``[x (W), y (H), z (H * W, row-major, NaN = no node)]``."""
    surfaces = [s for s in surfaces if s is not None]
    hdr = np.zeros((len(surfaces), HDR_COLS), dtype=np.int64)
    blocks, off = [], 0
    for k, s in enumerate(surfaces):
        H, W = s.z.shape
        hdr[k] = (H, W, off)
        blocks += [s.x, s.y, s.z.ravel()]
        off += W + H + H * W
    data = np.concatenate(blocks) if blocks else np.zeros(0)
    return hdr, np.ascontiguousarray(data, dtype=np.float64)


def triangle_hit(ox, oy, oz, dx, dy, dz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Ray parameter t >= 0 of the hit on triangle (a, b, c) (Moller-Trumbore, both faces, as a
    renderer without culling draws them), or NO_HIT."""
    e1x, e1y, e1z = bx - ax, by - ay, bz - az
    e2x, e2y, e2z = cx - ax, cy - ay, cz - az
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if det == 0.0:
        return NO_HIT
    inv = 1.0 / det
    sx, sy, sz = ox - ax, oy - ay, oz - az
    u = (sx * px + sy * py + sz * pz) * inv
    if u < -EDGE_EPS or u > 1.0 + EDGE_EPS:
        return NO_HIT
    qx = sy * e1z - sz * e1y
    qy = sz * e1x - sx * e1z
    qz = sx * e1y - sy * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if v < -EDGE_EPS or u + v > 1.0 + EDGE_EPS:
        return NO_HIT
    t = (e2x * qx + e2y * qy + e2z * qz) * inv
    if t < 0.0:
        return NO_HIT
    return t


def cell_hit(ox, oy, oz, dx, dy, dz, t_in, t_out, data, xo, yo, zo, W, i, j):
    """Nearest hit on the two triangles of cell (i, j), or NO_HIT (also when the cell is not
    meshed, or the beam passes wholly above or below its corners over [t_in, t_out])."""
    za = data[zo + i * W + j]
    zb = data[zo + i * W + j + 1]
    zc = data[zo + (i + 1) * W + j]
    zd = data[zo + (i + 1) * W + j + 1]
    if not (za == za and zb == zb and zc == zc and zd == zd):   # a NaN corner: no triangles
        return NO_HIT
    z_in = oz + t_in * dz
    z_out = oz + t_out * dz
    if min(z_in, z_out) > max(za, zb, zc, zd) + CULL_EPS:
        return NO_HIT
    if max(z_in, z_out) < min(za, zb, zc, zd) - CULL_EPS:
        return NO_HIT
    x0, x1 = data[xo + j], data[xo + j + 1]
    y0, y1 = data[yo + i], data[yo + i + 1]
    t1 = triangle_hit(ox, oy, oz, dx, dy, dz, x0, y0, za, x1, y0, zb, x1, y1, zd)
    t2 = triangle_hit(ox, oy, oz, dx, dy, dz, x0, y0, za, x1, y1, zd, x0, y1, zc)
    return min(t1, t2)


def locate(data, off, n, v):
    """Index k of the interval [a[k], a[k + 1]] of the ascending node coordinates
    ``a = data[off:off + n]`` that holds v, clamped to 0 .. n - 2. Starts from the uniform-grid
    guess (the written coordinates are within 1 mm of it) and walks."""
    a0 = data[off]
    step = (data[off + n - 1] - a0) / (n - 1)
    k = int(math.floor((v - a0) / step)) if step > 0.0 else 0
    k = max(0, min(n - 2, k))
    while k > 0 and v < data[off + k]:
        k -= 1
    while k < n - 2 and v >= data[off + k + 1]:
        k += 1
    return k


def slab(o, d, lo, hi, t0, t1):
    """[t0, t1] narrowed to where o + t d lies in [lo, hi] (empty: t0 > t1)."""
    if d == 0.0:
        if o < lo or o > hi:
            return 1.0, 0.0
        return t0, t1
    ta, tb = (lo - o) / d, (hi - o) / d
    return max(t0, min(ta, tb)), min(t1, max(ta, tb))


def next_crossing(data, off, k, o, d):
    """Ray parameter where o + t d leaves the interval [a[k], a[k + 1]] of the node
    coordinates ``a = data[off:]`` (NO_HIT when it never does)."""
    if d > 0.0:
        return (data[off + k + 1] - o) / d
    if d < 0.0:
        return (data[off + k] - o) / d
    return NO_HIT


def mesh_hit(ox, oy, oz, dx, dy, dz, t_max, data, H, W, off):
    """Nearest hit with t in [0, t_max] on one packed mesh, or NO_HIT: clip the beam's track to
    the mesh's extent, then visit the cells it crosses in order until one holds a hit."""
    if H < 2 or W < 2:
        return NO_HIT
    xo, yo = off, off + W
    zo = off + W + H
    t0, t1 = slab(ox, dx, data[xo], data[xo + W - 1], 0.0, t_max)
    t0, t1 = slab(oy, dy, data[yo], data[yo + H - 1], t0, t1)
    if t0 > t1:
        return NO_HIT
    # The entry point may sit on a cell boundary, where either neighbour is a valid start: the
    # walk leaves the wrong one at once (a zero-length visit that finds nothing).
    j = locate(data, xo, W, ox + t0 * dx)
    i = locate(data, yo, H, oy + t0 * dy)
    sj = 1 if dx > 0.0 else -1
    si = 1 if dy > 0.0 else -1
    t_in = t0
    while True:
        tx = next_crossing(data, xo, j, ox, dx)
        ty = next_crossing(data, yo, i, oy, dy)
        t_out = min(tx, ty, t1)
        t = cell_hit(ox, oy, oz, dx, dy, dz, t_in, t_out, data, xo, yo, zo, W, i, j)
        if t <= t_max:
            return t
        if t_out >= t1:
            return NO_HIT
        if tx <= ty:
            j += sj
            if j < 0 or j > W - 2:
                return NO_HIT
        else:
            i += si
            if i < 0 or i > H - 2:
                return NO_HIT
        t_in = max(t_in, t_out)


def cast_ray(ox, oy, oz, dx, dy, dz, t_max, hdr, data):
    """Nearest hit with t in [0, t_max] over every packed mesh (NaN for none); (ox, oy, oz) and
    the unit direction (dx, dy, dz) in the meshes' ENU coordinates."""
    best = NO_HIT
    for k in range(hdr.shape[0]):
        t = mesh_hit(ox, oy, oz, dx, dy, dz, t_max, data, hdr[k, 0], hdr[k, 1], hdr[k, 2])
        if t < best:
            best = t
    if best > t_max:
        return math.nan
    return best


def cast_beams(state, dirs_b, p_bs, t_min, t_max, hdr, data, out):
    """Slant ranges of the beams ``dirs_b`` [k, 3] (unit, body FRD) of a sensor at lever arm
    ``p_bs`` (body FRD) on a vehicle at plant ``state`` (NED position, Z-Y-X Euler angles) into
    ``out`` [k]: the nearest hit, NaN when it is nearer than t_min or there is none within
    t_max (a sensor's range gate). NED (n, e, d) is ENU (e, n, -d) in the meshes."""
    cf, sf = math.cos(state[3]), math.sin(state[3])
    ct, st = math.cos(state[4]), math.sin(state[4])
    cp, sp = math.cos(state[5]), math.sin(state[5])
    # R_NB, body FRD -> NED (Z-Y-X Euler), row by row
    r00, r01, r02 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
    r10, r11, r12 = ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp
    r20, r21, r22 = -st, sf * ct, cf * ct
    on = state[0] + r00 * p_bs[0] + r01 * p_bs[1] + r02 * p_bs[2]
    oe = state[1] + r10 * p_bs[0] + r11 * p_bs[1] + r12 * p_bs[2]
    od = state[2] + r20 * p_bs[0] + r21 * p_bs[1] + r22 * p_bs[2]
    for b in range(dirs_b.shape[0]):
        u, v, w = dirs_b[b, 0], dirs_b[b, 1], dirs_b[b, 2]
        dn = r00 * u + r01 * v + r02 * w
        de = r10 * u + r11 * v + r12 * w
        dd = r20 * u + r21 * v + r22 * w
        t = cast_ray(oe, on, -od, de, dn, -dd, t_max, hdr, data)
        out[b] = math.nan if t < t_min else t


_KERNELS: dict = {}


def kernels(compiled: bool | None = None) -> dict:
    """{"cast_beams": f, "cast_ray": f}: numba-compiled when ``compiled`` (default: when
    augdrake.physics.compiled is enabled), else these Python functions."""
    from augdrake.physics import compiled as _compiled
    if compiled is None:
        compiled = _compiled.enabled()
    if compiled not in _KERNELS:
        import sys
        if compiled:
            _KERNELS[compiled] = _compiled.compile_module(sys.modules[__name__],
                                                          ["cast_beams", "cast_ray"])
        else:
            _KERNELS[compiled] = {"cast_beams": cast_beams, "cast_ray": cast_ray}
    return _KERNELS[compiled]
