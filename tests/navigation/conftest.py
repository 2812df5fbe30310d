"""Known kinematic glider trajectories (real input for the navigation systems until a plant
is wired): steady glides through the water plus a uniform current over ground."""

import math

import numpy as np
import pytest


def yo_trajectory(*, speed=0.3, pitch_deg=26.0, aoa_deg=2.5, heading_deg=90.0, z_max=40.0,
                  n_yos=2, surface_s=240.0, first_surface_s=120.0, current_ne=(0.0, 0.2),
                  dt=1.0):
    """Times (N,) and states (12, N): surface drift, then n_yos x (dive, climb, surface).

    Through the water the glider moves at ``speed`` along glide path pitch + aoa on
    ``heading``; over ground the uniform current is added; at the surface it only drifts.
    """
    th, al, psi = math.radians(pitch_deg), math.radians(aoa_deg), math.radians(heading_deg)
    g = th + al
    w = speed * math.sin(g)
    uh = speed * math.cos(g)
    t_leg = z_max / w
    phases = [("surface", first_surface_s)]
    for _ in range(n_yos):
        phases += [("dive", t_leg), ("climb", t_leg), ("surface", surface_s)]
    t_end = sum(p[1] for p in phases)
    times = np.arange(0.0, t_end + dt / 2, dt)
    X = np.zeros((12, times.size))
    pos = np.zeros(3)
    k = 0
    t_phase0 = 0.0
    bounds = np.cumsum([p[1] for p in phases])
    cn, ce = current_ne
    for i, t in enumerate(times):
        while k < len(phases) - 1 and t > bounds[k] + 1e-9:
            t_phase0 = bounds[k]
            k += 1
        kind = phases[k][0]
        if kind == "surface":
            vn, ve, vd, theta = cn, ce, 0.0, 0.0
        elif kind == "dive":
            vn, ve, vd, theta = uh * math.cos(psi) + cn, uh * math.sin(psi) + ce, w, -th
        else:
            vn, ve, vd, theta = uh * math.cos(psi) + cn, uh * math.sin(psi) + ce, -w, th
        if i > 0:
            pos = pos + np.array([vn, ve, vd]) * (t - times[i - 1])
            pos[2] = min(max(pos[2], 0.0), z_max)
        # Body (FRD) velocity over ground = R^T v_ned for Z-Y-X angles (phi = 0).
        c, s = math.cos(theta), math.sin(theta)
        cp, sp = math.cos(psi), math.sin(psi)
        vx_h = cp * vn + sp * ve            # along heading
        vy_h = -sp * vn + cp * ve           # to starboard
        u = c * vx_h - s * vd
        wb = s * vx_h + c * vd
        X[:, i] = [pos[0], pos[1], pos[2], 0.0, theta, psi, u, vy_h, wb, 0.0, 0.0, 0.0]
    return times, X, dict(phases=phases, bounds=bounds, t_leg=t_leg, t_end=t_end)


@pytest.fixture
def make_yo():
    return yo_trajectory
