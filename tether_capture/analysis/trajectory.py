"""A solved flyby as columns of SI numbers, and its Fig. 10-style figure."""
from __future__ import annotations

import math

import numpy as np

from ..core import kernels as K
from ..core.conic import time_from_periapsis
from ..core.flyby import Solution
from ..core.capture import DESIGN_MARGIN_ECCENTRICITY


def trajectory_columns(sol: Solution, samples: int = 1001) -> dict:
    """Uniform samples in true anomaly of the continuous solution."""
    fs = np.linspace(sol.f_start, sol.f_end, int(samples))
    p = sol.p
    conic = K.conic_of(p)
    L = K.nominal_length(p)
    cols = {k: np.empty(len(fs)) for k in (
        "true_anomaly_rad", "time_s", "theta_rad", "theta_rate_rad_s", "phi_rad", "phi_rate_rad_s",
        "length_m", "length_rate_m_s", "payload_eccentricity", "main_eccentricity",
        "tension_cm_n", "control_tension_n")}
    for i, f in enumerate(fs):
        y = sol.state_at(f)
        fd = K.conic_anomaly_rate(f, *conic)
        cols["true_anomaly_rad"][i] = f
        cols["time_s"][i] = time_from_periapsis(f, *conic)
        cols["theta_rad"][i] = y[0]
        cols["theta_rate_rad_s"][i] = y[1] * fd
        cols["phi_rad"][i] = y[2]
        cols["phi_rate_rad_s"][i] = y[3] * fd
        cols["length_m"][i] = y[4] * L
        cols["length_rate_m_s"][i] = K.reel_rate(f, y, p)
        cols["payload_eccentricity"][i] = K.body_eccentricity(f, y, p, K.BODY_PAYLOAD)
        cols["main_eccentricity"][i] = K.body_eccentricity(f, y, p, K.BODY_MAIN)
        cols["tension_cm_n"][i] = K.tension_cm(f, y, p)
        cols["control_tension_n"][i] = K.control_tension(f, y, p, sol.node_f, sol.node_lambda)
    return cols


def flyby_figure(cols: dict, title: str, f_release: float | None = None):
    """Fig. 10-like: both end masses' eccentricities and the eq-29 tension vs true anomaly."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f_deg = np.degrees(cols["true_anomaly_rad"])
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    ax1.plot(f_deg, cols["payload_eccentricity"], label="payload e2")
    ax1.plot(f_deg, cols["main_eccentricity"], label="main spacecraft e1")
    ax1.axhline(DESIGN_MARGIN_ECCENTRICITY, color="k", lw=0.8, ls="--", label=f"capture threshold {DESIGN_MARGIN_ECCENTRICITY}")
    ax1.set_ylabel("osculating eccentricity")
    ax1.legend(loc="best", fontsize=8)
    ax2.plot(f_deg, cols["tension_cm_n"], color="C2")
    ax2.set_ylabel("tension at centre of mass, eq (29) [N]")
    ax3.plot(f_deg, np.degrees(cols["theta_rad"]), label="in-plane θ")
    ax3.plot(f_deg, np.degrees(cols["phi_rad"]), label="out-of-plane φ")
    ax3.set_ylabel("libration angle [deg]")
    ax3.set_xlabel("true anomaly of the centre of mass [deg]")
    ax3.legend(loc="best", fontsize=8)
    if f_release is not None:
        for ax in (ax1, ax2, ax3):
            ax.axvline(math.degrees(f_release), color="r", lw=0.8, ls=":")
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
