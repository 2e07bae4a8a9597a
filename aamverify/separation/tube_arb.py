"""One tracker step in arb ball arithmetic (python-flint, outward rounding): the error state
after a given command, to certify that a state's step leaves a candidate invariant box
(docs/separation.md, "Tube"). Shares no code with :mod:`tube_model` but the command itself (the
float tracker's choice, which is what is flown)."""

from __future__ import annotations

from flint import arb

__all__ = ["next_error"]


def _arc(x: arb, y: arb, psi: arb, s: int, v: arb, w: arb, t: arb) -> tuple[arb, arb, arb]:
    if s == 0:
        return x + v * t * psi.sin(), y + v * t * psi.cos(), psi
    psi1 = psi + s * w * t
    r = v / (s * w)
    return x + r * (psi.cos() - psi1.cos()), y + r * (psi1.sin() - psi.sin()), psi1


def next_error(v: float, w: float, dt: float, state: tuple[float, float, float],
               ctx: tuple[int, int, float], cmd: tuple[int, float]) -> tuple[arb, arb, arb]:
    """From error ``state = (along, cross, track)`` (m, m, rad; the reference at the origin on
    track 0) with the reference turning ``ctx = (r0, r1, tau)`` (rate r0·ω until tau s, then
    r1·ω), the error after one period commanded ``cmd = (s, turn time)``, as balls:
    along, cross, track error against the reference one period later."""
    V, W, DT = arb(v), arb(w), arb(dt)
    ea, ec, eh = (arb(c) for c in state)
    r0, r1, tau = ctx
    s, tt = cmd
    T = arb(tt)
    zero = arb(0)
    # flown: the arc for tt, then straight (x East = cross, y North = along)
    x, y, p = _arc(ec, ea, eh, s, V, W, T)
    x, y, p = _arc(x, y, p, 0, V, W, DT - T)
    # reference at dt
    ta = arb(min(tau, dt))
    xr, yr, pr = _arc(zero, zero, zero, r0, V, W, ta)
    if tau < dt:
        xr, yr, pr = _arc(xr, yr, pr, r1, V, W, DT - ta)
    dx, dy = x - xr, y - yr
    return dx * pr.sin() + dy * pr.cos(), dx * pr.cos() - dy * pr.sin(), p - pr
