"""Bogie Newton–Euler with measured accelerations: PS and WR forces without time integration.

Given the nest forces and the accelerations of the sideframes (at the nest) and of the axleboxes,
the sideframe and wheelset equations (1)–(4) are solved for the unknown forces instead of being
integrated:

- sideframe bounce and pitch (the axleboxes' accelerations give the pitch acceleration, since the
  primary is near rigid): F_P,front/rear = [F_S + m_sf (a_sf + g)] / 2 ± J_sf (a_f − a_r) / (4 L_w²);
- wheelset bounce and roll: Q_l + Q_r = F_Pl + F_Pr + m_w (a_w + g) and
  B (Q_l − Q_r) = J_wx φ̈ + y_p (F_Pl − F_Pr) − r0 ΣF_Cy, with φ̈ = (a_l − a_r) / (2 y_p) and the
  lateral creep force of the wheelset from the bogie's lateral balance (zero without lateral
  signals).

No track input, no drift, no step-size limit; it needs axlebox accelerometers. The primary roll
stiffness's moment on each wheelset comes from the wheelsets' roll (the integrated axlebox
accelerations). Neglected: the
longitudinal (H_wSf) term of the sideframe pitch, the gyroscopic moment and the primary's
compliance between sideframe and axlebox.
"""
from __future__ import annotations

import numpy as np

from scenarios import channels as ch
from scenarios.wagon import WagonParameters


def bogie_equilibrium(fss_z: np.ndarray, acc_sideframe_z: np.ndarray, acc_axlebox_z: np.ndarray,
                      wagon: WagonParameters, fss_y: np.ndarray | None = None,
                      acc_sideframe_y: np.ndarray | None = None,
                      axlebox_z: np.ndarray | None = None) -> dict:
    """PS and WR forces per wheel (w1l … w4r) from equilibrium.

    Parameters
    ----------
    fss_z : array (n, 4)  Nest forces b1l … b2r [N, compression +]
    acc_sideframe_z : array (n, 4)  [m/s²]
    acc_axlebox_z : array (n, 8)  [m/s²]
    wagon : WagonParameters
    fss_y : array (n, 4) or None  Lateral nest forces on the bolsters [N]
    acc_sideframe_y : array (n, 4) or None  [m/s²]
    axlebox_z : array (n, 8) or None  Axlebox heights [m] (double-integrated), for the roll
        moment of the primary roll stiffness: each sideframe rolls with the mean of its two
        wheelsets (as in :mod:`inverse.bogie`) and each axlebox passes k_pr (φ_sf − φ_w) to its
        wheelset; None leaves it out

    Returns
    -------
    dict with ``ps_z``, ``wr_z`` (n, 8) and, with lateral signals, ``ps_y``, ``wr_y`` (n, 8) [N]
    """
    g = wagon.gravity
    msf, jsf = wagon.sideframe.mass, wagon.sideframe.iyy
    mw, jwx = wagon.wheelset.mass, wagon.wheelset.ixx
    lw, yp, bc, r0 = (wagon.half_wheelbase, wagon.sideframe_y, wagon.contact_half_distance,
                      wagon.wheel_radius)
    n = fss_z.shape[0]
    ps = np.empty((n, 8))
    wr = np.empty((n, 8))
    lateral = fss_y is not None
    ps_y = np.zeros((n, 8)) if lateral else None
    wr_y = np.zeros((n, 8)) if lateral else None
    roll_moment = np.zeros((n, 4))
    if axlebox_z is not None:
        z = np.asarray(axlebox_z, dtype=float)
        phi = np.column_stack([(z[:, left] - z[:, right]) / (2 * yp)
                               for left, right in ch.WHEELSET_WHEELS])
        for i in range(2):
            phi_sf = 0.5 * (phi[:, 2 * i] + phi[:, 2 * i + 1])
            for j in range(2):
                roll_moment[:, 2 * i + j] = (2.0 * wagon.primary_roll_stiffness
                                             * (phi_sf - phi[:, 2 * i + j]))
    for i in range(2):
        for s in range(2):
            nest = 2 * i + s
            wf, wrr = ch.NEST_WHEEL_INDEX[nest]
            total = fss_z[:, nest] + msf * (acc_sideframe_z[:, nest] + g)
            pitch = jsf * (acc_axlebox_z[:, wf] - acc_axlebox_z[:, wrr]) / (4 * lw * lw)
            ps[:, wf] = 0.5 * total + pitch
            ps[:, wrr] = 0.5 * total - pitch
            if lateral:
                ay = acc_sideframe_y[:, nest] if acc_sideframe_y is not None else 0.0
                ps_y[:, wf] = ps_y[:, wrr] = 0.5 * (fss_y[:, nest] + msf * ay)
        for j in range(2):
            k = 2 * i + j
            wl, wr_ = ch.WHEELSET_WHEELS[k]
            al, ar = acc_axlebox_z[:, wl], acc_axlebox_z[:, wr_]
            total = ps[:, wl] + ps[:, wr_] + mw * (0.5 * (al + ar) + g)
            creep_y = np.zeros(n)
            if lateral:
                ay = (0.5 * (acc_sideframe_y[:, 2 * i] + acc_sideframe_y[:, 2 * i + 1])
                      if acc_sideframe_y is not None else 0.0)
                creep_y = ps_y[:, wl] + ps_y[:, wr_] + mw * ay
                wr_y[:, wl] = 0.5 * creep_y
                wr_y[:, wr_] = 0.5 * creep_y
            diff = (jwx * (al - ar) / (2 * yp) + yp * (ps[:, wl] - ps[:, wr_])
                    - r0 * creep_y - roll_moment[:, k]) / bc
            wr[:, wl] = 0.5 * (total + diff)
            wr[:, wr_] = 0.5 * (total - diff)
            if lateral:
                # the tread's cone angle tilts the normal forces inwards (see inverse.bogie)
                wr_y[:, wl] -= wagon.conicity * wr[:, wl]
                wr_y[:, wr_] += wagon.conicity * wr[:, wr_]
    out = {"ps_z": ps, "wr_z": wr}
    if lateral:
        out["ps_y"] = ps_y
        out["wr_y"] = wr_y
    return out
