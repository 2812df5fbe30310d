"""OceanGliders OG1.0 trajectory NetCDF from a Slocum ``dba`` mission log.

OG1.0 (https://github.com/OceanGlidersCommunity/OG-format-user-manual) is the community's
common glider format: one file per mission, a trajectory discrete-sampling geometry along the
``N_MEASUREMENTS`` dimension, NetCDF-4 (its string variables rule NetCDF-3 out, hence the
netCDF4 library here and scipy for the classic CF trajectory file). The file is built from what
the glider itself recorded (the dba rows, one per control cycle), not from the simulator's
truth, so tools written for real OG1 files (profile splitting by PHASE, GPS/dead-reckoning
comparisons) see a simulated mission as they would a real one. The simulator's true position
is added as the non-OG1 variables ``LATITUDE_TRUE`` / ``LONGITUDE_TRUE`` when the log has it
(``xs_true_lat``/``xs_true_lon``): OG1 allows variables it does not frame.

Works on any dba with ``m_present_time`` and ``m_depth`` (or ``m_pressure``), e.g. a real
glider's dbd2asc output: ``augdrake og1 FILE.dba``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..physics.actuators import THRUSTER_OFF_W
from ..slocum.mission import INVALID_LATLON, ddmm_to_deg
from .dba import read_dba

FILL = -9999.9
TIME_FILL = -1.0
SURFACE_DEPTH_M = 1.0                 # PHASE: at or above this depth the glider is surfacing
MOVING_M_S = 0.02                     # PHASE: |depth rate| above this is ascent / descent
INFLEXION_CYCLES = 2                  # PHASE: cycles either side of an inflection counter step

# OG1 phase vocabulary (vocabularyCollection/phase.md)
PHASE_UNKNOWN, PHASE_ASCENT, PHASE_DESCENT, PHASE_SURFACING, PHASE_PARKING, PHASE_INFLEXION, \
    PHASE_PROPELLED = range(7)
PHASE_METHOD = (
    f"from the glider's own m_depth, m_depth_rate (+ down), m_tot_num_inflections and "
    f"m_thruster_power per control cycle: surfacing at depth <= {SURFACE_DEPTH_M} m; inflexion "
    f"within {INFLEXION_CYCLES} cycles of an inflection count step; propelled while the "
    f"thruster draws power (m_thruster_power >= {THRUSTER_OFF_W:g} W); else descent / ascent "
    f"at |depth rate| > {MOVING_M_S} m/s, else parking")

_VOCAB = "https://vocab.nerc.ac.uk/collection/OG1/current/"
# the dba columns an OG1 file is made of (only these are read: a 30-day log is ~0.6 GB)
_COLUMNS = ("m_present_time", "m_mission_start_time", "m_depth", "m_pressure", "m_depth_rate",
            "m_lat", "m_lon", "m_gps_lat", "m_gps_lon", "m_gps_status", "m_heading",
            "m_pitch", "m_roll", "m_tot_num_inflections", "m_thruster_power", "xs_true_lat",
            "xs_true_lon")


def _degrees(v) -> np.ndarray:
    """Slocum signed DDMM.MMMM column -> decimal degrees (the mission parser's conversion);
    Slocum's 69696969 "no value yet" and NaN -> NaN."""
    return np.array([ddmm_to_deg(x) if math.isfinite(x) and x != INVALID_LATLON else math.nan
                     for x in np.asarray(v, float).tolist()], dtype=float)


def glider_phase(depth, depth_rate, inflections, thruster_w) -> np.ndarray:
    """OG1 PHASE per row (see ``PHASE_METHOD``); NaN inputs count as not moving / no thrust."""
    depth = np.asarray(depth, float)
    n = len(depth)
    rate = np.nan_to_num(np.asarray(depth_rate, float))
    phase = np.full(n, PHASE_PARKING, dtype=np.int8)
    phase[rate > MOVING_M_S] = PHASE_DESCENT
    phase[rate < -MOVING_M_S] = PHASE_ASCENT
    if thruster_w is not None:
        # the same cut-off as the plant's (a real log's float noise is no running motor)
        phase[np.nan_to_num(np.asarray(thruster_w, float)) >= THRUSTER_OFF_W] = PHASE_PROPELLED
    if inflections is not None and n > 1:
        inf = np.asarray(inflections, float)
        steps = np.flatnonzero(np.diff(inf) > 0) + 1
        for k in steps:
            phase[max(0, k - INFLEXION_CYCLES):k + INFLEXION_CYCLES + 1] = PHASE_INFLEXION
    phase[depth <= SURFACE_DEPTH_M] = PHASE_SURFACING
    phase[~np.isfinite(depth)] = PHASE_UNKNOWN
    return phase


def _finite(a) -> np.ndarray:
    return a[np.isfinite(a)] if a is not None else np.zeros(0)


def _first_finite(a) -> float:
    f = _finite(a)
    return float(f[0]) if len(f) else FILL


def _stamp(t: float) -> str:
    return time.strftime("%Y%m%dT%H%M%S", time.gmtime(t))


def og1_id(platform_serial: str, start_time_unix: float, data_mode: str = "P") -> str:
    """OG1 file id, ``<platform_serial>_<start_date>_<data_mode>``."""
    return f"{platform_serial}_{_stamp(start_time_unix)}_{data_mode}"


def glider_name(tags: dict, dba_path: Path) -> str:
    """The glider's name from a dba header: ``filename`` is ``<glider>-<segment>``, on a real
    glider (``unit_097-2021-100-0-0``) and on ours (``<autoexec name or vehicle>-<mission>``),
    so ``simulate`` and ``augdrake og1`` of the same dba name the glider alike."""
    fn = tags.get("filename", dba_path.stem)
    ours = "-" + dba_path.stem
    return fn[:-len(ours)] if fn.endswith(ours) and len(fn) > len(ours) else fn.split("-")[0]


def dba_to_og1(dba_path, nc_path=None, *, platform_serial: str | None = None,
               platform_name: str | None = None, data_mode: str = "P",
               attrs: dict | None = None,
               simulated: bool = True) -> Path:
    """Write the OG1.0 NetCDF of one dba mission log; returns its path.

    ``nc_path``: default ``<id>.nc`` beside the dba (OG1 naming). ``platform_serial``: OG1
    form for a Slocum is ``unit_<number>``; default ``unit_<platform_name>`` (the name itself
    when it already has that form). ``platform_name``: default the glider name of the dba
    header (``glider_name``). ``data_mode``:
    OG1's data-mode letter; a simulated mission's full onboard record is "P" (the whole
    internal record, as after recovery, no QC). ``attrs``: extra or overriding global
    attributes (e.g. contributor_name / contributor_email, which OG1 wants for the PI).
    ``date_created`` is the last logged time, not the wall clock, so that one scenario and seed
    give the same file content."""
    dba_path = Path(dba_path)
    tags, names, units, data = read_dba(dba_path, columns=_COLUMNS)
    col = {n: i for i, n in enumerate(names)}
    if "m_present_time" in col:
        # A row with no time cannot be placed on OG1's TIME axis (nor name the file)
        timed = np.isfinite(data[:, col["m_present_time"]])
        if data.shape[0] and not timed.any():
            raise InputError("no row has a time (m_present_time is NaN throughout)",
                             file=str(dba_path), field="m_present_time")
        data = data[timed]

    def get(name, required=False):
        if name in col:
            return data[:, col[name]]
        if required:
            raise InputError(f"the dba has no {name} column (needed for OG1)",
                             file=str(dba_path), field=name)
        return None

    t = get("m_present_time", required=True)
    if len(t) == 0:
        raise InputError("the dba has no data rows", file=str(dba_path))
    depth = get("m_depth")
    pres_bar = get("m_pressure")
    if depth is None and pres_bar is None:
        raise InputError("the dba has neither m_depth nor m_pressure (needed for OG1 DEPTH)",
                         file=str(dba_path), field="m_depth")
    lat = _degrees(get("m_lat")) if "m_lat" in col else None
    lon = _degrees(get("m_lon")) if "m_lon" in col else None
    if depth is None:           # TEOS-10 depth from pressure at the glider's latitude
        import gsw
        at = np.where(np.isfinite(lat), lat, 45.0) if lat is not None else 45.0
        depth = -gsw.z_from_p(pres_bar * 10.0, at)
    name = platform_name or glider_name(tags, dba_path)
    serial = platform_serial or (name if name.startswith("unit_") else f"unit_{name}")
    start = get("m_mission_start_time")
    t0 = float(start[0]) if start is not None and np.isfinite(start[0]) else float(t[0])
    ident = og1_id(serial, t0, data_mode)
    nc_path = Path(nc_path) if nc_path is not None else dba_path.parent / f"{ident}.nc"

    gps_ok = None
    if "m_gps_lat" in col and "m_gps_lon" in col:
        glat, glon = _degrees(get("m_gps_lat")), _degrees(get("m_gps_lon"))
        status = get("m_gps_status")
        valid = np.isfinite(glat) & np.isfinite(glon)
        if status is not None:
            valid &= status == 0
        # A fix is logged once, on the cycle it arrives (the sensor holds its last value).
        new = valid.copy()
        new[1:] &= (glat[1:] != glat[:-1]) | (glon[1:] != glon[:-1]) | ~valid[:-1]
        gps_ok = new
    phase = glider_phase(depth, get("m_depth_rate"), get("m_tot_num_inflections"),
                         get("m_thruster_power"))

    def write(path):
        import netCDF4
        with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
            nc.createDimension("N_MEASUREMENTS", None)

            def var(vname, values, dtype="f8", fill=FILL, **a):
                v = nc.createVariable(vname, dtype, ("N_MEASUREMENTS",), fill_value=fill)
                arr = np.asarray(values, float)
                v[:] = np.where(np.isfinite(arr), arr, fill).astype(dtype)
                v.setncatts(a)
                return v

            def scalar(vname, value, dtype=str, **a):
                v = nc.createVariable(vname, dtype, ())
                # v[...] for both: netCDF4 >= 1.7 refuses v[0] on a 0-d variable and
                # assignValue on a variable-length string
                v[...] = str(value) if dtype is str else value
                v.setncatts(a)

            tm = dict(calendar="gregorian", units="seconds since 1970-01-01T00:00:00Z",
                      valid_min=1e9, valid_max=4e9)
            var("TIME", t, fill=TIME_FILL, long_name="Time elapsed since 1970-01-01T00:00:00Z",
                standard_name="time", time_vocabulary=_VOCAB + "TIME/", **tm)
            ll = dict(interpolation_methodology="glider dead reckoning between GPS fixes "
                      "(Slocum m_lat/m_lon)")
            var("LATITUDE", lat if lat is not None else np.full(len(t), np.nan),
                long_name="Latitude north (WGS84)", standard_name="latitude",
                units="degrees_north", valid_min=-90.0, valid_max=90.0,
                latitude_vocabulary=_VOCAB + "LAT/", **ll)
            var("LONGITUDE", lon if lon is not None else np.full(len(t), np.nan),
                long_name="longitude of each measurement and GPS location",
                standard_name="longitude", units="degrees_east", valid_min=-180.0,
                valid_max=180.0, longitude_vocabulary=_VOCAB + "LON/", **ll)
            var("DEPTH", depth, long_name="Depth below surface of the water body",
                standard_name="depth", units="m", positive="down", valid_min=0.0,
                valid_max=10000.0, depth_vocabulary=_VOCAB + "DEPTH/",
                coordinates="TIME LATITUDE LONGITUDE", interpolation_methodology="none")
            if gps_ok is not None:
                var("TIME_GPS", np.where(gps_ok, t, np.nan), fill=TIME_FILL,
                    long_name="time of each GPS location", **tm)
                var("LATITUDE_GPS", np.where(gps_ok, glat, np.nan),
                    long_name="latitude of each GPS location", standard_name="latitude",
                    units="degrees_north", valid_min=-90.0, valid_max=90.0)
                var("LONGITUDE_GPS", np.where(gps_ok, glon, np.nan),
                    long_name="longitude of each GPS location", standard_name="longitude",
                    units="degrees_east", valid_min=-180.0, valid_max=180.0)
            if pres_bar is not None:
                var("PRES", pres_bar * 10.0, dtype="f4", long_name="Pressure",
                    standard_name="sea_water_pressure", units="dbar",
                    vocabulary=_VOCAB + "PRES/", coordinates="TIME LATITUDE LONGITUDE DEPTH")
            for og, slocum, std, long in (
                    ("HEADING", "m_heading", "platform_orientation", "glider heading (true)"),
                    ("PITCH", "m_pitch", "platform_pitch", "glider pitch, + nose up"),
                    ("ROLL", "m_roll", "platform_roll", "glider roll, + starboard down")):
                v = get(slocum)
                if v is not None:
                    deg = np.degrees(v)
                    if og == "HEADING":
                        deg = np.mod(deg, 360.0)
                    var(og, deg, dtype="f4", long_name=long, standard_name=std, units="degrees",
                        vocabulary=_VOCAB + f"{og}/", coordinates="TIME LATITUDE LONGITUDE DEPTH")
            v = nc.createVariable("PHASE", "i1", ("N_MEASUREMENTS",), fill_value=np.int8(0))
            v[:] = phase
            v.setncatts(dict(long_name="behavior of the glider at sea",
                             phase_vocabulary="https://github.com/OceanGlidersCommunity/"
                             "OG-format-user-manual/blob/main/vocabularyCollection/phase.md",
                             phase_calculation_method=PHASE_METHOD,
                             flag_values=np.arange(7, dtype=np.int8),
                             flag_meanings="unknown ascent descent surfacing parking inflexion "
                             "propelled"))
            if "xs_true_lat" in col and "xs_true_lon" in col:
                for vname, s, std, u in (("LATITUDE_TRUE", "xs_true_lat", "latitude",
                                          "degrees_north"),
                                         ("LONGITUDE_TRUE", "xs_true_lon", "longitude",
                                          "degrees_east")):
                    var(vname, _degrees(get(s)), long_name=f"simulated true {std} (not an "
                        "OG1 variable; augdrake truth)", standard_name=std, units=u)

            scalar("TRAJECTORY", f"{serial}_{_stamp(t0)}", cf_role="trajectory_id",
                   long_name="trajectory name")
            scalar("WMO_IDENTIFIER", "", long_name="wmo id",
                   comment="none: a simulated glider has no WMO number")
            scalar("PLATFORM_MODEL", "Slocum G2",
                   long_name="model of the glider",
                   platform_model_vocabulary="https://vocab.nerc.ac.uk/collection/B76/current/"
                   "B7600001/")
            scalar("PLATFORM_SERIAL_NUMBER", serial, long_name="glider serial number")
            scalar("PLATFORM_NAME", name, long_name="Local or nickname of the glider")
            scalar("PLATFORM_MAKER", "Teledyne Webb Research", long_name="glider manufacturer")
            scalar("DEPLOYMENT_TIME", t0, dtype="f8", long_name="date of deployment",
                   standard_name="time", calendar="gregorian",
                   units="seconds since 1970-01-01T00:00:00Z")
            dlat = _first_finite(glat if gps_ok is not None else lat)
            dlon = _first_finite(glon if gps_ok is not None else lon)
            scalar("DEPLOYMENT_LATITUDE", dlat, dtype="f8", long_name="latitude of deployment")
            scalar("DEPLOYMENT_LONGITUDE", dlon, dtype="f8", long_name="longitude of deployment")

            g = dict(
                title="OceanGliders trajectory file" + (" (simulated)" if simulated else ""),
                platform="sub-surface gliders",
                platform_vocabulary="https://vocab.nerc.ac.uk/collection/L06/current/27/",
                id=ident,
                naming_authority="augdrake",
                internal_mission_identifier=tags.get("mission_name", ""),
                contributor_name="n/a", contributor_email="n/a",
                contributor_role="Principal Investigator",
                contributor_role_vocabulary="http://vocab.nerc.ac.uk/collection/W08/current/"
                "CONT0004/",
                contributing_institutions="n/a", contributing_institutions_role="Operator",
                contributing_institutions_role_vocabulary="https://vocab.nerc.ac.uk/collection/"
                "W08/current/",
                rtqc_method="No QC applied",
                start_date=_stamp(t0),
                date_created=_stamp(float(t[-1])),
                time_coverage_start=_stamp(float(t[0])),
                time_coverage_end=_stamp(float(t[-1])),
                featureType="trajectory",
                Conventions="CF-1.10, ACDD-1.3, OG-1.0",
                source=f"Slocum dba {dba_path.name}",
            )
            for key, arr in (("geospatial_lat", _finite(lat)), ("geospatial_lon", _finite(lon)),
                             ("geospatial_vertical", _finite(depth))):
                if len(arr):
                    g[f"{key}_min"], g[f"{key}_max"] = float(arr.min()), float(arr.max())
            if simulated:
                g["comment"] = ("Simulated with augdrake (Drake glider simulator): the glider's "
                                "own sensor record of a simulated mission, not observations. "
                                "date_created is the simulated end time.")
            g.update({k: str(v) for k, v in (attrs or {}).items()})
            nc.setncatts(g)


    return _write_atomically(nc_path, write)


def _write_atomically(nc_path: Path, write) -> Path:
    """``write(path)`` to ``<nc_path>.part``, renamed to ``nc_path`` when complete: a failure
    (a full disk, a path that is a directory, a library error) leaves no truncated file behind
    and is an OSError naming ``nc_path``."""
    nc_path.parent.mkdir(parents=True, exist_ok=True)
    part = nc_path.with_name(nc_path.name + ".part")
    try:
        write(part)
        os.replace(part, nc_path)
    except OSError as e:
        part.unlink(missing_ok=True)
        raise OSError(e.errno, e.strerror or str(e), str(nc_path)) from e
    except Exception as e:  # noqa: BLE001 - a NetCDF library failure is a failed write
        part.unlink(missing_ok=True)
        raise OSError(None, f"cannot write the OG1 file ({type(e).__name__}: {e})",
                      str(nc_path)) from e
    return nc_path

__all__ = ["dba_to_og1", "og1_id", "glider_phase", "glider_name"]
