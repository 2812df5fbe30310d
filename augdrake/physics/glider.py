"""6-DOF hybrid-glider dynamics (spec glider-model.md section 2), scalar-generic.

M nu' + C_RB(nu) nu + C_A(nu_r) nu_r + D nu_r + g(eta) = tau_H + tau_fin + tau_thrust,
M = M_RB + M_A, nu_r = nu - nu_c. Written with scalar arithmetic only (no numpy matrices), so
the same code runs on float (fast), AutoDiffXd (linearization) and symbolic Expression.

The centre of gravity's lateral offset y_g (a trim error of tenths of a millimetre, which
lists the glider by y_g / z_g) enters the restoring moments only: its inertial coupling
(m y_g ~ 0.03 kg m, beside m z_g ~ 0.5) is neglected, so the 6x6 mass matrix splits exactly
into a longitudinal block (u, w, q) and a lateral block (v, p, r); each is solved as a 3x3
system by Cramer's rule, which is both generic and cheap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..vehicles.params import VehicleParams

# State layout: eta = [x, y, z, phi, theta, psi] (NED, Z-Y-X Euler), nu = [u, v, w, p, q, r].
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
NUM_STATES = 12

# Below this |cos(theta)| the Euler kinematics are singular (theta = +-90 deg).
GIMBAL_COS = 1e-6
# Regularizes sqrt(u^2 + w^2) at rest so sin/cos of alpha stay finite for AutoDiff;
# the forces are proportional to U^2 and vanish there anyway.
_EPS_V2 = 1e-12
# The seafloor input when there is none (m): far below any glider, so the contact terms are 0.
NO_BOTTOM = 1.0e9
# Seafloor contact (both plants). The damping ramps in over the first CONTACT_RAMP_M of
# penetration so the normal force starts from zero (no impulse at first touch), and the
# friction is Coulomb regularised below CONTACT_SLIP_M_S so it is smooth at rest.
CONTACT_RAMP_M = 0.01
CONTACT_SLIP_M_S = 0.01


class EulerSingularityError(RuntimeError):
    pass


def spheroid_added_mass_ratios(a: float, b: float, eccentricity: str = "paper"):
    """Non-dimensional prolate-spheroid added mass: (k_u, k_w, k_q) with
    X_udot = -k_u m, Y_vdot = Z_wdot = -k_w m, M_qdot = N_rdot = -k_q m."""
    e = 1.0 - (b / a) ** 2 if eccentricity == "paper" else math.sqrt(1.0 - (b / a) ** 2)
    ln = math.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e * e) / e ** 3 * (0.5 * ln - e)
    beta0 = 1.0 / e ** 2 - (1.0 - e * e) / (2.0 * e ** 3) * ln
    k_u = alpha0 / (2.0 - alpha0)
    k_w = beta0 / (2.0 - beta0)
    k_q = (0.2 * (b * b - a * a) ** 2 * (alpha0 - beta0)
           / (2.0 * (b * b - a * a) + (b * b + a * a) * (beta0 - alpha0)))
    return k_u, k_w, k_q


@dataclass(frozen=True)
class GliderConstants:
    """Everything the right-hand side needs, as plain floats (derived once from the params)."""
    m_h: float
    m_s: float
    m_w0: float
    x_s0: float
    x_h: float
    x_w0: float
    tank_area: float
    z_g: float
    dx_v: float
    rho_ref: float
    grav: float
    # Inertia: explicit (I_explicit True) or prolate-spheroid factors times the mass.
    inertia_explicit: bool
    i_xx: float
    i_yy: float
    i_zz: float
    # Added mass: explicit values (kg, kg m^2, positive = -derivative) or ratios times mass.
    added_explicit: bool
    a_u: float
    a_v: float
    a_w: float
    a_p: float
    a_q: float
    a_r: float
    # Linear damping (<= 0).
    d_u: float
    d_v: float
    d_w: float
    d_p: float
    d_q: float
    d_r: float
    # Hull polar, with 1/2 A_h folded in (multiply by rho U^2).
    half_area: float
    cd0: float
    cd2: float
    cl1: float
    cl2: float
    cm1: float
    drag_scale: float
    # Fin.
    fin_half_area: float
    fin_cla: float
    fin_cd0: float
    fin_x: float
    fin_z: float
    # Free surface: buoyancy fades over |z| < surface_band (0 = no free surface).
    surface_band: float = 0.0
    # Seafloor contact: the hull's lowest point is ``belly`` below the CB (the hull radius);
    # normal spring (N/m) and damper (N s/m) on the penetration, Coulomb friction coefficient.
    belly: float = 0.0
    contact_k: float = 0.0
    contact_c: float = 0.0
    contact_mu: float = 0.0
    # Roll moment of the hull and wings in sideslip (m/rad, times 1/2 rho A_h U^2 beta; 0 = none).
    roll_sideslip: float = 0.0
    # Lateral CG offset (m, + starboard), in the restoring moments only (module docstring).
    y_g: float = 0.0
    # The fin angle of no rudder force (rad).
    fin_neutral: float = 0.0

    @staticmethod
    def from_params(p: VehicleParams) -> "GliderConstants":
        mp = p.mass
        a = p.hull.length_m / 2.0
        b = p.hull.radius_m
        if mp.inertia_kg_m2 is not None:
            ixx, iyy, izz = mp.inertia_kg_m2
            inertia_explicit = True
        else:  # per unit mass; the spec's (paper's) prolate-spheroid form
            ixx, iyy, izz = 8.0 / 15.0 * b * b, 4.0 / 15.0 * (a * a + b * b), 4.0 / 15.0 * (a * a + b * b)
            inertia_explicit = False
        am = p.added_mass.explicit
        if am is not None:
            added = (-am.X_udot_kg, -am.Y_vdot_kg, -am.Z_wdot_kg,
                     -am.K_pdot_kg_m2, -am.M_qdot_kg_m2, -am.N_rdot_kg_m2)
        else:
            k_u, k_w, k_q = spheroid_added_mass_ratios(a, b, p.added_mass.eccentricity)
            added = (k_u, k_w, k_w, 0.0, k_q, k_q)
        d = p.damping
        h = p.hull_hydrodynamics
        f = p.fin
        return GliderConstants(
            m_h=mp.hull_mass_kg, m_s=mp.battery_mass_kg, m_w0=mp.neutral_ballast_mass_kg,
            x_s0=mp.battery_x0_m,
            # Hull mass centre that puts the CG at the CB at neutral (d_b = 0, V_b = 0); with
            # water in the tank at neutral (m_w0) it must balance that too.
            x_h=-(mp.battery_mass_kg * mp.battery_x0_m
                  + mp.neutral_ballast_mass_kg * p.ballast.x0_m) / mp.hull_mass_kg,
            x_w0=p.ballast.x0_m, tank_area=math.pi * p.ballast.radius_m ** 2,
            z_g=mp.cg_below_cb_m, dx_v=mp.trim_offset_x_m,
            rho_ref=p.reference_density_kg_m3, grav=p.gravity_m_s2,
            inertia_explicit=inertia_explicit, i_xx=ixx, i_yy=iyy, i_zz=izz,
            added_explicit=am is not None,
            a_u=added[0], a_v=added[1], a_w=added[2], a_p=added[3], a_q=added[4], a_r=added[5],
            d_u=d.X_u_n_s_m, d_v=d.Y_v_n_s_m, d_w=d.Z_w_n_s_m,
            d_p=d.K_p_n_m_s_rad, d_q=d.M_q_n_m_s_rad, d_r=d.N_r_n_m_s_rad,
            half_area=0.5 * math.pi * b * b, cd0=h.cd0, cd2=h.cd_alpha2_per_rad2,
            cl1=h.cl_per_rad, cl2=h.cl_per_rad2, cm1=h.cm_per_rad, drag_scale=h.drag_scale,
            fin_half_area=0.5 * f.area_m2, fin_cla=f.lift_slope_per_rad, fin_cd0=f.cd0,
            fin_x=f.x_m, fin_z=f.z_m, fin_neutral=f.neutral_rad,
            surface_band=b if p.free_surface else 0.0,
            roll_sideslip=h.roll_sideslip_per_rad, y_g=mp.cg_lateral_m,
            belly=b, **contact_constants(mp.dry_mass_kg),
        )


def contact_constants(mass_kg: float) -> dict:
    """A stiff, critically damped seafloor for a glider of this mass. With the added mass about
    equal to the dry mass the contact mode is ~5 rad/s: far stiffer than the glider's net weight
    needs (a 3 N heavy glider rests ~1 mm in) yet slower than the roll mode (~16 1/s) that sets
    the explicit schemes' step (augdrake.simconfig.rk3_stable_step), so contact costs no step
    size. Friction 0.5 (hull on sand/mud): a glider lying on the bottom does not slide."""
    k = 50.0 * mass_kg
    return dict(contact_k=k, contact_c=2.0 * math.sqrt(k * 2.0 * mass_kg), contact_mu=0.5)


def mass_and_cg(c: GliderConstants, battery_m, ballast_m3, rho):
    """Total mass (kg) and x of the centre of gravity (m) for battery offset d_b, ballast V_b."""
    m_w = c.m_w0 + rho * ballast_m3
    m = c.m_h + c.m_s + m_w
    x_s = c.x_s0 + battery_m
    x_w = c.x_w0 + ballast_m3 / c.tank_area
    x_g = (c.x_h * c.m_h + x_s * c.m_s + x_w * m_w) / m + c.dx_v
    return m, x_g


def submerged_fraction(m, band, z):
    """Fraction of the displaced volume under water at CB depth z: a C1 smoothstep from 0 at
    z = -band (hull one radius out of the water) to 1 at z = +band; band 0: no free surface.
    Shared by the 6-DOF and the kinematic plant."""
    if band <= 0.0:
        return 1.0
    t = m.min(m.max((z + band) / (2.0 * band), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def rotation_body_to_ned(m, phi, theta, psi):
    """J1 (spec section 1) as nine scalars, row-major."""
    return _rotation(m.cos(phi), m.sin(phi), m.cos(theta), m.sin(theta), m.cos(psi), m.sin(psi))


def _rotation(cf, sf, ct, st, cp, sp):
    return (cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st,
            sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf,
            -st, ct * sf, ct * cf)


def relative_velocity(m, x, current_ned):
    """Body-frame linear velocity relative to the water: v - R^T v_c."""
    R = rotation_body_to_ned(m, x[3], x[4], x[5])
    cn, ce, cd = current_ned
    ucb = R[0] * cn + R[3] * ce + R[6] * cd
    vcb = R[1] * cn + R[4] * ce + R[7] * cd
    wcb = R[2] * cn + R[5] * ce + R[8] * cd
    return x[6] - ucb, x[7] - vcb, x[8] - wcb, (ucb, vcb, wcb)


def check_euler(m, theta, cos_theta):
    """Fail loudly, not silently, at the Euler-angle singularity (theta = +-90 deg)."""
    if m.is_float and abs(cos_theta) < GIMBAL_COS:
        raise EulerSingularityError(
            f"pitch reached {math.degrees(theta):.3f} deg: Euler-angle kinematics are singular "
            "at +-90 deg (the glider is flying vertically)")


def euler_kinematics(R, sf, cf, st, ct, u, v, w, p, q, r):
    """eta' = J(eta) nu (spec section 1): J1 = R (row-major, from ``_rotation``) and the Z-Y-X
    Euler-rate matrix J2."""
    tt = st / ct
    return (R[0] * u + R[1] * v + R[2] * w,
            R[3] * u + R[4] * v + R[5] * w,
            R[6] * u + R[7] * v + R[8] * w,
            p + sf * tt * q + cf * tt * r,
            cf * q - sf * r,
            (sf * q + cf * r) / ct)


def angle_of_attack(m, u_r, w_r):
    return m.atan2(w_r, u_r)


def _solve3(m, a11, a12, a13, a21, a22, a23, a31, a32, a33, b1, b2, b3):
    c11 = a22 * a33 - a23 * a32
    c12 = a23 * a31 - a21 * a33
    c13 = a21 * a32 - a22 * a31
    det = a11 * c11 + a12 * c12 + a13 * c13
    x1 = (b1 * c11 + b2 * (a13 * a32 - a12 * a33) + b3 * (a12 * a23 - a13 * a22)) / det
    x2 = (b1 * c12 + b2 * (a11 * a33 - a13 * a31) + b3 * (a13 * a21 - a11 * a23)) / det
    x3 = (b1 * c13 + b2 * (a12 * a31 - a11 * a32) + b3 * (a11 * a22 - a12 * a21)) / det
    return x1, x2, x3


def seafloor_penetration(m, belly, z, seafloor_m):
    """How far (m, >= 0) the hull's lowest point, ``belly`` below the CB at depth z, is below
    the seafloor at depth ``seafloor_m``; 0 off the bottom."""
    return m.max(z + belly - seafloor_m, 0.0)


def contact_force_ned(m, c: GliderConstants, pen, vn, ve, vd):
    """Seafloor reaction on the hull (NED, N) for penetration ``pen`` and the hull's velocity
    over ground (vn, ve, vd): a spring-damper normal force that only pushes (never holds the
    glider down when it lifts off) and regularised Coulomb friction against sliding. Exactly 0
    off the bottom (pen = 0), so free flight is unchanged."""
    ramp = m.min(pen / CONTACT_RAMP_M, 1.0)
    fn = m.max(c.contact_k * pen + c.contact_c * vd * ramp, 0.0)
    slip = m.sqrt(vn * vn + ve * ve + CONTACT_SLIP_M_S * CONTACT_SLIP_M_S)
    f = c.contact_mu * fn / slip
    return -f * vn, -f * ve, -fn


def sideslip_roll_moment(m, c: GliderConstants, rho, U2, ur, vr, wr):
    """Roll moment (N m) of the hull and wings in sideslip beta = atan(v_r / |(u_r, w_r)|):
    1/2 rho A_h U^2 C_l,beta beta, the K_MR beta V^2 of the Slocum lateral model (Graver
    2005, ch. 5; Bhatta 2006's identified Slocum coefficients as tabulated by Mahmoudian,
    Geisbert & Woolsey 2010: K_MR = -58.3 kg/rad, i.e. C_l,beta = -3.3 m/rad on A_h; these
    two values are quoted from memory of that table, not yet checked against the paper). It is
    the moment of the lateral force distribution about the CB other than the fin's, which
    acts at its own lever arm (-fin_z Y_F): the wing-body side force and the wings' dihedral
    effect. Negative: a glider sideslipping to starboard rolls to port. In a rudder turn
    (sideslip out of the turn) it rolls the glider into the turn, against the fin's own roll
    (the fin sits above the CB)."""
    beta = m.atan2(vr, m.sqrt(ur * ur + wr * wr + _EPS_V2))
    return rho * U2 * c.half_area * c.roll_sideslip * beta


def glider_derivatives(m, c: GliderConstants, x, battery_m, ballast_m3, fin_rad, thrust_n,
                       current_ned, rho, seafloor_m=1.0e9):
    """Time derivative of the 12-state [eta, nu] (tuple of 12 scalars of x's type).
    ``seafloor_m``: the seafloor depth under the glider (m, + down; NO_BOTTOM for none)."""
    phi, theta, psi = x[3], x[4], x[5]
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]

    cf, sf = m.cos(phi), m.sin(phi)
    ct, st = m.cos(theta), m.sin(theta)
    cp, sp = m.cos(psi), m.sin(psi)
    check_euler(m, theta, ct)

    mass, xg = mass_and_cg(c, battery_m, ballast_m3, rho)
    zg = c.z_g
    W = mass * c.grav
    B = (c.m_h + c.m_s + c.m_w0) * (rho / c.rho_ref) * c.grav * submerged_fraction(m, c.surface_band, x[2])

    # --- Rigid-body mass matrix blocks (y_g neglected) ----------------------------------------
    if c.inertia_explicit:
        ixx, iyy, izz = c.i_xx, c.i_yy, c.i_zz
    else:
        ixx, iyy, izz = c.i_xx * mass, c.i_yy * mass, c.i_zz * mass
    if c.added_explicit:
        au, av, aw, ap, aq, ar = c.a_u, c.a_v, c.a_w, c.a_p, c.a_q, c.a_r
    else:
        au, av, aw, ap, aq, ar = (c.a_u * mass, c.a_v * mass, c.a_w * mass,
                                  c.a_p * mass, c.a_q * mass, c.a_r * mass)

    # --- Velocity relative to the water -------------------------------------------------------
    R = _rotation(cf, sf, ct, st, cp, sp)
    cn, ce, cd = current_ned
    ucb = R[0] * cn + R[3] * ce + R[6] * cd
    vcb = R[1] * cn + R[4] * ce + R[7] * cd
    wcb = R[2] * cn + R[5] * ce + R[8] * cd
    ur, vr, wr = u - ucb, v - vcb, w - wcb

    # --- Rigid-body Coriolis C_RB(nu) nu = [w x P, v x P + w x H] ------------------------------
    # P = M11 nu1 + M12 nu2, H = M21 nu1 + M22 nu2 with r_g = (xg, 0, zg).
    P1 = mass * (u + zg * q)
    P2 = mass * (v - zg * p + xg * r)
    P3 = mass * (w - xg * q)
    H1 = mass * (-zg * v) + ixx * p
    H2 = mass * (zg * u - xg * w) + iyy * q
    H3 = mass * (xg * v) + izz * r
    crb = (q * P3 - r * P2, r * P1 - p * P3, p * P2 - q * P1,
           v * P3 - w * P2 + q * H3 - r * H2,
           w * P1 - u * P3 + r * H1 - p * H3,
           u * P2 - v * P1 + p * H2 - q * H1)

    # --- Added mass M_A = T M_A,cg T' (spec 2.3), blocks written out -------------------------
    # Longitudinal (u, w, q) and lateral (v, p, r) entries.
    A_uu = au + zg * zg * aq
    A_uw = -xg * zg * aq
    A_uq = -zg * aq
    A_ww = aw + xg * xg * aq
    A_wq = xg * aq
    A_qq = aq
    A_vv = av + zg * zg * ap + xg * xg * ar
    A_vp = zg * ap
    A_vr = -xg * ar
    A_pp = ap
    A_rr = ar
    # Added-mass Coriolis on nu_r (angular part of nu_c is zero).
    PA1 = A_uu * ur + A_uw * wr + A_uq * q
    PA2 = A_vv * vr + A_vp * p + A_vr * r
    PA3 = A_uw * ur + A_ww * wr + A_wq * q
    HA1 = A_vp * vr + A_pp * p
    HA2 = A_uq * ur + A_wq * wr + A_qq * q
    HA3 = A_vr * vr + A_rr * r
    ca = (q * PA3 - r * PA2, r * PA1 - p * PA3, p * PA2 - q * PA1,
          vr * PA3 - wr * PA2 + q * HA3 - r * HA2,
          wr * PA1 - ur * PA3 + r * HA1 - p * HA3,
          ur * PA2 - vr * PA1 + p * HA2 - q * HA1)
    # A current fixed in NED turns in the body frame: d(nu_c)/dt = -omega x nu_c. The added
    # mass responds to d(nu_r)/dt, so M_A d(nu_c)/dt moves to the right-hand side.
    dcu = -(q * wcb - r * vcb)
    dcv = -(r * ucb - p * wcb)
    dcw = -(p * vcb - q * ucb)
    fc = (A_uu * dcu + A_uw * dcw, A_vv * dcv, A_uw * dcu + A_ww * dcw,
          A_vp * dcv, A_uq * dcu + A_wq * dcw, A_vr * dcv)

    # --- Hydrostatics tau_R = -g(eta), CB at the origin (Fossen's g(eta)) -------------------
    WB = W - B
    zW = zg * W
    xW = xg * W
    yW = c.y_g * W
    # y_g lists the glider and, pitched, yaws it: y_g W sin(theta) turns a diving and a
    # climbing glider opposite ways, as its list does through the tilted lift.
    g_eta = (WB * st, -WB * ct * sf, -WB * ct * cf, zW * ct * sf - yW * ct * cf,
             zW * st + xW * ct * cf, -xW * ct * sf - yW * st)

    # --- Hull lift / drag / moment ------------------------------------------------------------
    U2 = ur * ur + vr * vr + wr * wr
    Vxz = m.sqrt(ur * ur + wr * wr + _EPS_V2)
    sa, ca_ = wr / Vxz, ur / Vxz
    alpha = m.atan2(wr, ur)
    qdyn = rho * U2
    FD = qdyn * c.half_area * (c.cd0 + c.cd2 * alpha * alpha) * c.drag_scale
    FL = qdyn * c.half_area * (c.cl1 * alpha + c.cl2 * alpha * alpha)
    MH = qdyn * c.half_area * (c.cm1 * alpha)
    XH = FL * sa - FD * ca_
    ZH = -FL * ca_ - FD * sa

    # --- Fin / rudder at (fin_x, 0, fin_z) ---------------------------------------------------
    vf = vr + c.fin_x * r - c.fin_z * p
    Uf2 = ur * ur + vf * vf
    beta_f = m.atan2(vf, m.sqrt(ur * ur + _EPS_V2))
    # Flat-plate shape a sin(x) cos(x): the lift slope a at small angles, but bounded and
    # stalled beyond 45 deg, so a glider at rest in a cross current (beta_f -> 90 deg) does not
    # get a lift that grows without bound.
    af = fin_rad - c.fin_neutral + beta_f
    clf = c.fin_cla * m.sin(af) * m.cos(af)
    qf = rho * Uf2 * c.fin_half_area
    YF = -qf * clf
    XF = -qf * (c.fin_cd0 + clf * clf / math.pi)

    # --- Seafloor contact, through the CB (body frame: R^T F_ned) ------------------------------
    pen = seafloor_penetration(m, c.belly, x[2], seafloor_m)
    vn = R[0] * u + R[1] * v + R[2] * w
    ve = R[3] * u + R[4] * v + R[5] * w
    vd = R[6] * u + R[7] * v + R[8] * w
    Fn, Fe, Fd = contact_force_ned(m, c, pen, vn, ve, vd)
    XB = R[0] * Fn + R[3] * Fe + R[6] * Fd
    YB = R[1] * Fn + R[4] * Fe + R[7] * Fd
    ZB = R[2] * Fn + R[5] * Fe + R[8] * Fd

    # --- Right-hand side ----------------------------------------------------------------------
    f1 = thrust_n + XH + XF + XB + c.d_u * ur - crb[0] - ca[0] - g_eta[0] + fc[0]
    f2 = YF + YB + c.d_v * vr - crb[1] - ca[1] - g_eta[1] + fc[1]
    f3 = ZH + ZB + c.d_w * wr - crb[2] - ca[2] - g_eta[2] + fc[2]
    KB = sideslip_roll_moment(m, c, rho, U2, ur, vr, wr)
    f4 = -c.fin_z * YF + KB + c.d_p * p - crb[3] - ca[3] - g_eta[3] + fc[3]
    f5 = MH + c.fin_z * XF + c.d_q * q - crb[4] - ca[4] - g_eta[4] + fc[4]
    f6 = c.fin_x * YF + c.d_r * r - crb[5] - ca[5] - g_eta[5] + fc[5]

    # --- Solve M nu' = f, longitudinal and lateral blocks ------------------------------------
    m_uu, m_uw, m_uq = mass + A_uu, A_uw, mass * zg + A_uq
    m_ww, m_wq, m_qq = mass + A_ww, -mass * xg + A_wq, iyy + A_qq
    du, dw, dq = _solve3(m, m_uu, m_uw, m_uq, m_uw, m_ww, m_wq, m_uq, m_wq, m_qq, f1, f3, f5)
    m_vv, m_vp, m_vr = mass + A_vv, -mass * zg + A_vp, mass * xg + A_vr
    m_pp, m_rr = ixx + A_pp, izz + A_rr
    dv, dp, dr = _solve3(m, m_vv, m_vp, m_vr, m_vp, m_pp, 0.0, m_vr, 0.0, m_rr, f2, f4, f6)

    return euler_kinematics(R, sf, cf, st, ct, u, v, w, p, q, r) + (du, dv, dw, dp, dq, dr)
