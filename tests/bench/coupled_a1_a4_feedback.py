#!/usr/bin/python3
"""Is both small -> both large (A1 -> A4) of deploy/systems/coupled-duffing.toml
reachable with the actuator on oscillator 1 only? A hand-written feedback, not
a learned policy: make x1 follow c * v2 (a = clip(K (c v2 - x1) - D v1 +
beta x1^3, -F, F), K = 20, D = 5), so the spring kappa (x1 - x2) pushes x2
along its velocity and pumps its energy; after T2 the control stops and the
system runs free for 200 periods. Starts on A1 at phi = 0. Prints, per bound
F, gain c and T2, the attractor reached (each oscillator small or large by
max |x| over the last 50 periods, > 3: large), max |x1| during control and
the impulse sum |a| dt, against the reward's success bonus of 100 (README
"Bring your own system"). Debian's python3-scipy; about a minute.
  /usr/bin/python3 tests/bench/coupled_a1_a4_feedback.py
"""
import numpy as np
from scipy.integrate import solve_ivp

DELTA, ALPHA, BETA, GAMMA, OMEGA, KAPPA = 0.1, 1.0, 0.04, 1.0, 1.4, 0.05
PERIOD = 2 * np.pi / OMEGA


def rhs(t, s, control):
    x1, v1, x2, v2 = s
    a = control(s) if control else 0.0
    force = GAMMA * np.cos(OMEGA * t)
    return [v1, -DELTA * v1 - ALPHA * x1 - BETA * x1**3 - KAPPA * (x1 - x2) + force + a,
            v2, -DELTA * v2 - ALPHA * x2 - BETA * x2**3 - KAPPA * (x2 - x1) + force]


def free_amplitudes(s0, t0):
    sol = solve_ivp(rhs, [t0, t0 + 200 * PERIOD], s0, args=(None,), rtol=1e-8, atol=1e-8,
                    dense_output=True)
    y = sol.sol(np.linspace(t0 + 150 * PERIOD, t0 + 200 * PERIOD, 4000))
    return np.abs(y[0]).max(), np.abs(y[2]).max()


def name(a1, a2):
    return {(False, False): "A1", (False, True): "A2", (True, False): "A3",
            (True, True): "A4"}[(a1 > 3, a2 > 3)]


def main():
    # A1: both oscillators on their small orbit, sampled at phi = 0.
    a1 = solve_ivp(rhs, [0, 300 * PERIOD], [0, 0, 0, 0], args=(None,), rtol=1e-9,
                   atol=1e-9).y[:, -1]
    print("A1 at phi = 0: x1 %.4f v1 %.4f x2 %.4f v2 %.4f; free amplitudes %.3f %.3f"
          % (*a1, *free_amplitudes(a1, 0.0)))
    print("%5s %3s %4s  %-8s %10s %10s %9s" % ("F", "c", "T2", "reached", "max|x1|", "impulse",
                                             "amps"))
    for bound in (20, 50, 100, 200):
        for gain in (2, 4, 8):
            for t2 in (30, 60):
                def control(s, F=bound, c=gain):
                    x1, v1, _, v2 = s
                    return max(-F, min(F, 20 * (c * v2 - x1) - 5 * v1 + BETA * x1**3))

                sol = solve_ivp(rhs, [0, t2], a1, args=(control,), rtol=1e-7, atol=1e-7,
                                max_step=0.05)
                u = np.array([abs(control(sol.y[:, k])) for k in range(sol.y.shape[1])])
                # sum |a| dt, trapezoids over the solver's steps
                impulse = float(np.sum(0.5 * (u[1:] + u[:-1]) * np.diff(sol.t)))
                amps = free_amplitudes(sol.y[:, -1], t2)
                print("%5d %3d %4d  %-8s %10.1f %10.0f %4.2f %4.2f"
                      % (bound, gain, t2, name(*amps), np.abs(sol.y[0]).max(), impulse, *amps),
                      flush=True)


if __name__ == "__main__":
    main()
