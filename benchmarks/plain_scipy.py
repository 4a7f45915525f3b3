"""What a user would otherwise write: scipy.solve_ivp (DOP853) on Eq. (31a), events at the switching
surfaces x = -1, 0, 1 (non-terminal, for the record), state carried from one frequency to the next.
It calls the library's equation of motion, so both sides integrate the same model."""

import numpy as np
from scipy.integrate import solve_ivp

from hbm_core.model.equation import Model


def make_rhs(model, omega):
    def rhs(t, y):
        return [y[1], model.acceleration(omega * t, y[0], y[1], omega)[0]]
    return rhs


def events(model):
    evs = []
    for c in model.levels:
        def ev(t, y, c=c):
            return y[0] - c
        evs.append(ev)
    return evs


def integrate_periods(model, y0, omega, periods, rtol=1e-8, atol=1e-10):
    T = 2 * np.pi / omega
    sol = solve_ivp(make_rhs(model, omega), (0.0, periods * T), y0, method="DOP853", rtol=rtol, atol=atol,
                    events=events(model))
    return sol


def sweep(params, omegas, periods=200, rtol=1e-8, atol=1e-10):
    """Per frequency: `periods` mesh periods from the previous state, then RMS over one more period."""
    model = Model(params)
    y = [model.static_deflection(), 0.0]
    out = []
    nfev = 0
    for w in omegas:
        sol = integrate_periods(model, y, w, periods, rtol, atol)
        y = list(sol.y[:, -1])
        T = 2 * np.pi / w
        last = solve_ivp(make_rhs(model, w), (periods * T, (periods + 1) * T), y, method="DOP853", rtol=rtol,
                         atol=atol, events=events(model), dense_output=True)
        tt = np.linspace(periods * T, (periods + 1) * T, 400, endpoint=False)
        x = last.sol(tt)[0]
        out.append((w, float(np.mean(x)), float(np.std(x))))
        nfev += sol.nfev + last.nfev
    return out, nfev
