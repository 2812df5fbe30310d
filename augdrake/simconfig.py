"""Simulator settings that suit a glider, as Drake's own ``SimulatorConfig``.

Measured on this project's 2-core machine (benchmarks/dynamics.py, 1 h of flight):
explicit RK3 is stability-limited by the roll mode (eigenvalue about -15 1/s for the
verification vehicle: I_xx is only ~0.3 kg m^2) to ~0.17 s steps as soon as the glider turns or
feels a cross current (~1,900x real time), while the L-stable Radau IIA (3rd order, error
controlled) takes 5-10 s steps on the same run (~14,500x). So the default is radau3 with a 10 s
maximum step; runge_kutta3 (or any Drake scheme) is one YAML line away.

Accuracy 1e-2 (benchmarks/RESULTS.md, "accuracy"): against a 1e-5 reference, 1 h of benchmark
(a) ends 0.9 m away at 1e-2 and 1.9 m at 1e-3; the 4.5 h default mission ends 30 m (1e-2) and
19 m (1e-3) from it after 3.2 km, with 168 / 170 / 171 (reference) inflections; 24 h of the
kinematic benchmark (c) flies the reference's 14 inflections and 3 waypoints at 1e-2 (1e-3: 13
and 2: over a day a Slocum mission's event timing is chaotic at any of these accuracies). Both radau3
and RK3 need ~1.7x fewer derivative evaluations at 1e-2 (radau's Newton iterations converge to
the looser tolerance sooner). Set ``accuracy`` in a scenario's ``simulator:`` for more.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import GetIntegrationSchemes

from .errors import InputError

DEFAULTS = dict(integration_scheme="radau3", max_step_size=10.0, accuracy=1e-2,
                use_error_control=True, target_realtime_rate=0.0)
# The settings a scenario may give: the installed Drake's SimulatorConfig fields (Drake 1.58
# dropped publish_every_time_step, which 1.51 still has).
SETTINGS = frozenset(n for n in ("integration_scheme", "max_step_size", "accuracy",
                                 "use_error_control", "target_realtime_rate",
                                 "publish_every_time_step", "start_time")
                     if hasattr(SimulatorConfig(), n))


def default_simulator_config() -> SimulatorConfig:
    return SimulatorConfig(**DEFAULTS)


def simulator_config_from_dict(data: dict[str, Any] | None, *, file: str | None = None,
                               line: int | None = None, field: str = "simulator"
                               ) -> SimulatorConfig:
    """Overlay user settings (Drake SimulatorConfig field names) on the glider defaults."""
    cfg = default_simulator_config()
    if not data:
        return cfg
    if not isinstance(data, dict):
        raise InputError("expected a mapping of SimulatorConfig fields", file=file, line=line,
                         field=field)
    lines = getattr(data, "key_lines", {})
    for k in data:
        if k not in SETTINGS:
            raise InputError(f"unknown simulator setting (known: {', '.join(sorted(SETTINGS))})",
                             file=file, line=lines.get(k, line), field=f"{field}.{k}")
    scheme = data.get("integration_scheme")
    if scheme is not None and scheme not in GetIntegrationSchemes():
        raise InputError(f"unknown integration_scheme {scheme!r} (Drake has: "
                         f"{', '.join(GetIntegrationSchemes())})", file=file,
                         line=lines.get("integration_scheme", line),
                         field=f"{field}.integration_scheme")
    try:
        cfg = yaml_load_typed(schema=SimulatorConfig, data=_yaml_dump(dict(data)), defaults=cfg)
    except Exception as e:  # pydrake's yaml reports type problems as RuntimeError
        raise InputError(str(e).splitlines()[0], file=file, line=line, field=field) from None
    if cfg.max_step_size <= 0 or cfg.accuracy <= 0:
        raise InputError("max_step_size and accuracy must be > 0", file=file, line=line,
                         field=field)
    return cfg


def _yaml_dump(d):
    import yaml
    return yaml.safe_dump(d)


def make_simulator(diagram, config: SimulatorConfig | None = None, context=None) -> Simulator:
    config = config or default_simulator_config()
    sim = Simulator(diagram, context) if context is not None else Simulator(diagram)
    ApplySimulatorConfig(config, sim)
    # Witness-function isolation reads the accuracy from the context, not the integrator.
    sim.get_mutable_context().SetAccuracy(config.accuracy)
    return sim


def scenario_simulator_config(scenario, models, params=()) -> SimulatorConfig:
    """The scenario's simulator settings; when it names no integration scheme, pick the one
    measured fastest for its plants (benchmarks/RESULTS.md): radau3 when any plant is 6-DOF
    (the roll mode makes explicit schemes crawl), runge_kutta3 when none is (the flight model
    is not stiff: 2.4x faster).

    Many 6-DOF gliders in one diagram used to get runge_kutta3 too: radau3's Newton
    iterations on the stacked system failed often and each failure cost a finite-difference
    Jacobian of the whole diagram (10 gliders, 900 s, accuracy 1e-2: 778 failures). Those
    failures came from the servos' state law (slope 0 on the rate-limited ramp, -1/tau in the
    band; the plant now anchors them per step, augdrake.physics.plant.anchored_servo_rates_into):
    benchmark (d), 30 min: 12 failures, 37 evaluations per 4 s tick against runge_kutta3's 78
    at its 0.157 s stability cap; 1 h: 17.8 s vs 29.0 s CPU, each glider's end point within
    1.6-4.0 m of the runge_kutta3 run, the same inflection times.

    ``params``: the vehicles' VehicleParams. With runge_kutta3 (the user's choice), 6-DOF
    vehicles and no ``max_step_size`` of the user's, the step is capped at RK3's stability
    limit on the fastest mode of each 6-DOF plant (:func:`rk3_stable_step`): the error
    controller otherwise grows the step past it and rejects the result (benchmark (d), 4 h:
    17,839 rejected steps, 327,168 evaluations; capped: 216 and 281,460, 8 % faster)."""
    data = dict(scenario.simulator or {})
    if "integration_scheme" not in data:
        if not any(m == "dynamic" for m in models):
            data["integration_scheme"] = "runge_kutta3"
    cfg = simulator_config_from_dict(data)
    if cfg.integration_scheme == "runge_kutta3" and "max_step_size" not in data:
        seen = {}           # one linearization per distinct vehicle (ten copies of one)
        for p in params:
            if p.model == "dynamic" and repr(p) not in seen:
                seen[repr(p)] = rk3_stable_step(p)
        if seen:
            cfg.max_step_size = min(cfg.max_step_size, *seen.values())
    return cfg


def _rk3_growth(z):
    return np.abs(1.0 + z + z * z / 2.0 + z ** 3 / 6.0)


def rk3_stable_step(params) -> float:
    """The largest step (s) for which explicit third-order Runge-Kutta is stable on every mode
    of the 6-DOF plant linearized about a steady 26-degree dive (|R(h lambda)| <= 1 with R the
    RK3 stability polynomial; for a real eigenvalue h = 2.51/|lambda|). For the field vehicle
    the roll mode, lambda ~ -16 1/s (I_xx is only ~0.3 kg m^2), gives 0.157 s. inf when no
    trim is found (then nothing is capped)."""
    from .linearize import trim_and_linearize
    try:
        lin = trim_and_linearize(params, ballast_m3=0.5 * params.actuators.ballast_volume_m3.max,
                                 pitch_rad=-0.4538)
    except Exception:        # no steady dive for this vehicle: leave the step to the controller
        return math.inf
    t = np.linspace(0.0, 3.0, 30_001)[1:]          # |h lambda| up to 3 (RK3's region ends ~2.5)
    best = math.inf
    for lam in lin.eigenvalues():
        if abs(lam) < 1e-9 or lam.real >= 0.0:
            continue                                 # neutral or unstable modes: no bound
        z = t * (lam / abs(lam))
        out = np.flatnonzero(_rk3_growth(z) > 1.0 + 1e-12)
        if len(out):
            best = min(best, float(t[out[0] - 1] / abs(lam)) if out[0] > 0 else 0.0)
    return best
