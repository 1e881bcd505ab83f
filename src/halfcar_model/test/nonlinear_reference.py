"""An independent reference for the nonlinear half-car: Newton's laws per body, the element laws
written out again, integrated by ``scipy.integrate.solve_ivp`` (Radau, rtol 1e-8) from kink to
kink (every contact, stop, table breakpoint and damper direction change is an event at which
the integration stops and restarts, so each piece has a smooth right-hand side), and across
the road's breakpoints.

Nothing here is imported from ``halfcar_model.nonlinear`` or ``matrices``: only the vehicle's
parameter values and the elements' parameter values are shared.
"""

from __future__ import annotations

import numpy as np
import scipy.integrate

G_STD = 9.80665


def static_loads(v):
    """Tyre loads at rest on a flat road from the moment balance about each axle, N."""
    a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position
    L = a + b
    front = G_STD * (v.front_unsprung_mass + (v.body_mass * b + v.seat_mass * (b + ls)) / L)
    rear = G_STD * (v.rear_unsprung_mass + (v.body_mass * a + v.seat_mass * (a - ls)) / L)
    return front, rear


class Axle:
    """The element laws of one axle, as plain functions of deflection / compression."""

    def __init__(self, v, elements, axle):
        e = elements.axle(axle)
        self.e = e
        self.k = getattr(v, f'{axle}_suspension_stiffness')
        self.c = getattr(v, f'{axle}_suspension_damping')
        self.kt = getattr(v, f'{axle}_tire_stiffness')
        self.ct = getattr(v, f'{axle}_tire_damping')
        self.G = static_loads(v)[0 if axle == 'front' else 1]

    @staticmethod
    def _table(xs, fs, x):
        xs, fs = np.asarray(xs), np.asarray(fs)
        if x <= xs[1]:
            j = 0
        elif x >= xs[-2]:
            j = xs.size - 2
        else:
            j = int(np.searchsorted(xs, x, side='right')) - 1
        return fs[j] + (fs[j + 1] - fs[j]) / (xs[j + 1] - xs[j]) * (x - xs[j])

    def suspension_force(self, delta, rate):
        """Dynamic suspension force, + = tension (pulls body and wheel together), N."""
        e = self.e
        spring = self._table(e.spring_deflection, e.spring_force, delta) if e.spring_deflection \
            else self.k * delta
        if e.damper_velocity:
            damper = self._table(e.damper_velocity, e.damper_force, rate)
        elif e.damper_bound > 0 or e.damper_rebound > 0:
            cb = e.damper_bound or self.c
            cr = e.damper_rebound or self.c
            damper = (cb if rate < 0 else cr) * rate
        else:
            damper = self.c * rate
        stop = 0.0
        if e.bump_stop_stiffness > 0 or e.bump_stop_progression > 0:
            pen = -delta - e.bump_stop_travel
            if pen > 0:
                stop -= e.bump_stop_stiffness * pen + e.bump_stop_progression * pen ** 2
        if e.rebound_stop_stiffness > 0 or e.rebound_stop_progression > 0:
            pen = delta - e.rebound_stop_travel
            if pen > 0:
                stop += e.rebound_stop_stiffness * pen + e.rebound_stop_progression * pen ** 2
        return spring + damper + stop

    def tire_load(self, comp, rate):
        """Total tyre load (static + dynamic, + = compression), N; comp = road - unsprung."""
        load = self.G + self.kt * comp + self.ct * rate
        if self.e.tire_lift_off and (self.G / self.kt + comp <= 0 or load <= 0):
            return 0.0
        return load

    def switches(self, delta, rate, comp, crate):
        """Functions whose zeros are the kinks of this axle's laws."""
        e, out = self.e, []
        if e.tire_lift_off:
            out.append(self.G / self.kt + comp)
            if self.ct > 0:
                out.append(self.G + self.kt * comp + self.ct * crate)
        if e.bump_stop_stiffness > 0 or e.bump_stop_progression > 0:
            out.append(-delta - e.bump_stop_travel)
        if e.rebound_stop_stiffness > 0 or e.rebound_stop_progression > 0:
            out.append(delta - e.rebound_stop_travel)
        for x in e.damper_velocity[1:-1]:
            out.append(rate - x)
        if e.damper_bound > 0 or e.damper_rebound > 0:
            out.append(rate)
        for x in e.spring_deflection[1:-1]:
            out.append(delta - x)
        return out


class HalfCarReference:
    """The nonlinear half-car by Newton's laws; ``ride(t, q1, q2, y0)`` integrates it over a
    road given at the times t (piecewise linear between them)."""

    def __init__(self, v, elements):
        self.v = v
        self.front, self.rear = Axle(v, elements, 'front'), Axle(v, elements, 'rear')

    def _coords(self, t, y):
        v = self.v
        a, b = v.cg_to_front_axle, v.cg_to_rear_axle
        zs, zb, th, z1, z2, vs, vb, om, v1, v2 = y
        q, qd = self._road_piece(t)
        d1, r1 = zb + a * th - z1, vb + a * om - v1
        d2, r2 = zb - b * th - z2, vb - b * om - v2
        return (d1, r1, q[0] - z1, qd[0] - v1), (d2, r2, q[1] - z2, qd[1] - v2)

    def rhs(self, t, y):
        v = self.v
        a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position
        zs, zb, th, z1, z2, vs, vb, om, v1, v2 = y
        (d1, r1, c1, cr1), (d2, r2, c2, cr2) = self._coords(t, y)
        f1 = self.front.suspension_force(d1, r1)
        f2 = self.rear.suspension_force(d2, r2)
        t1 = self.front.tire_load(c1, cr1) - self.front.G
        t2 = self.rear.tire_load(c2, cr2) - self.rear.G
        seat = v.seat_stiffness * (zs - zb - ls * th) + v.seat_damping * (vs - vb - ls * om)
        return np.array([
            vs, vb, om, v1, v2,
            -seat / v.seat_mass,
            (seat - f1 - f2) / v.body_mass,
            (ls * seat - a * f1 + b * f2) / v.pitch_inertia,
            (f1 + t1) / v.front_unsprung_mass,
            (f2 + t2) / v.rear_unsprung_mass,
        ])

    def _switches(self, t, y):
        cf, cr = self._coords(t, y)
        return np.array(self.front.switches(*cf) + self.rear.switches(*cr))

    def _switch(self, i, t, y):
        """Switch ``i`` at (t, y): solve_ivp asks every event in turn at the same point, so
        the switches are computed once per point (the same values as one by one)."""
        key = (t, y.tobytes())
        if self._last_key != key:
            self._last_key, self._last_switches = key, self._switches(t, y)
        return self._last_switches[i]

    def ride(self, t, q1, q2, y0, rtol=1e-8, atol=1e-11):
        """States (len(t), 10) at the times t, and the event times (kinks) met. The default
        tolerances keep the reference's own error orders of magnitude below what the tests
        assert against it; tighter ones cost CPU and change nothing a test can see."""
        self._t, self._q = np.asarray(t, float), np.column_stack([q1, q2])
        # pieces: between the road's slope changes
        slope = np.diff(self._q, axis=0)
        change = np.flatnonzero(np.any(np.abs(np.diff(slope, axis=0)) > 0, axis=1)) + 1
        breaks = np.concatenate([[0], change, [self._t.size - 1]])
        y = np.asarray(y0, float)
        out = np.empty((self._t.size, 10))
        out[0] = y
        kinks = []
        for lo, hi in zip(breaks[:-1], breaks[1:]):
            # the road on this piece is linear: its value and slope from sample lo
            slope = (self._q[lo + 1] - self._q[lo]) / (self._t[lo + 1] - self._t[lo])
            self._road_piece = lambda tt, lo=lo, slope=slope: (
                self._q[lo] + (tt - self._t[lo]) * slope, slope)
            t0, t_end = self._t[lo], self._t[hi]
            while t0 < t_end:
                s0 = self._switches(t0 + 1e-12 * (t_end - t0), y)
                events = []
                self._last_key = None                      # a new piece: the road changed
                for i in range(s0.size):
                    def ev(tt, yy, i=i):
                        return self._switch(i, tt, yy)
                    ev.terminal, ev.direction = True, 0
                    events.append(ev)
                sel = (self._t > t0) & (self._t <= t_end)
                sol = scipy.integrate.solve_ivp(self.rhs, (t0, t_end), y, method='Radau',
                                                rtol=rtol, atol=atol, events=events or None,
                                                dense_output=True)
                if not sol.success:
                    raise RuntimeError(sol.message)
                t_stop = sol.t[-1]
                inside = sel & (self._t <= t_stop)
                if inside.any():
                    out[inside] = sol.sol(self._t[inside]).T
                y = sol.y[:, -1]
                if t_stop < t_end:
                    kinks.append(t_stop)
                    # step just past the kink so the event does not fire again at once
                    t_next = min(t_end, t_stop + 1e-9)
                    y = y + (t_next - t_stop) * self.rhs(t_stop, y)
                    t0 = t_next
                else:
                    t0 = t_end
        return out, kinks

    def loads(self, t, states, q1, q2):
        """Total tyre loads (N, 2) along a ride."""
        self._t, self._q = np.asarray(t, float), np.column_stack([q1, q2])
        out = np.empty((len(t), 2))
        qd = np.vstack([np.zeros((1, 2)), np.diff(self._q, axis=0) / np.diff(self._t)[:, None]])
        for k in range(len(t)):
            y = states[k]
            out[k, 0] = self.front.tire_load(q1[k] - y[3], qd[k, 0] - y[8])
            out[k, 1] = self.rear.tire_load(q2[k] - y[4], qd[k, 1] - y[9])
        return out


def step_road(wheelbase, shape, fs, speed=40 / 3.6, duration=1.6):
    """Times (s) and wheel inputs (m) of a ``'drop'`` (10 cm down) or a ``'bump'`` (8 cm high,
    1 m long) reached by the front wheel 0.1 s into the ride, sampled at fs."""
    n, lag = int(duration * fs), int(round(wheelbase * fs / speed))
    x = (np.arange(n + lag + 10) - lag - int(0.1 * fs)) * speed / fs      # m from the feature
    if shape == 'drop':
        front = np.where(x > 0, -0.1, 0.0)
    else:
        front = np.where((x > 0) & (x <= 1.0), 0.08, 0.0)
    from road_profile.wheel_inputs import wheel_input_pair
    q1, q2 = (q[:n] for q in wheel_input_pair(front, fs, wheelbase, speed))
    return np.arange(n) / fs, q1, q2


def zero_crossings(s, t):
    """Times where s changes sign, by linear interpolation between samples."""
    i = np.flatnonzero(np.sign(s[:-1]) != np.sign(s[1:]))
    return t[i] + s[i] / (s[i] - s[i + 1]) * (t[i + 1] - t[i])
