"""Slocum glider mission language and onboard controller (pure Python, no Drake).

- ``defaults``: augdrake's own masterdata-like table (behaviors' b_args with units, codes and
  limits; sensors with defaults and units).
- ``mission``: ``.mi``/``.ma`` parser and linter (``parse_mission`` collects diagnostics,
  ``load_mission`` raises the first as an ``InputError`` with file:line).
- ``engine``: ``SlocumEngine(mission).step(t, sensors) -> c_* commands`` once per
  ``u_cycle_time``; ``actuator_commands`` (SI plant inputs) and ``sensors_from_status``
  (m_* from the ``glider_status`` vector).
- ``mlog``: ``MissionLog`` writing the dba-like log and the behavior-transition log as it goes.
- ``extctl``: the backseat-driver protocol, glider side (sentences, extctl.ini, session); the
  pty/TCP endpoint and lockstep coupling are ``augdrake.backseat``.

The Drake wrapper is ``augdrake.systems.slocum_controller.SlocumController``; the builder is
``augdrake.diagrams.slocum.add_slocum_controller``.
"""
