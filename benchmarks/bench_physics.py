"""Physics backend speed: batched (pymunk.batch) against the plain per-body loop.

``python benchmarks/bench_physics.py``: vehicle control-steps per second at B = 1000 with
the default 10 sub-steps (what the agreement tests use), side by side with the plain
approach (a Python loop that sets each body's force and reads its state every sub-step),
and how the cost grows from B = 100 to 10,000. Prints figures, asserts nothing.
"""

from __future__ import annotations

import time

import numpy as np
import pymunk

from bvphys.model.controllers import LinearController
from bvphys.model.world import World
from bvphys.sim.backends import RunSpec, make_backend


def batched_rate(b: int, steps: int) -> float:
    """Control-steps per second of the physics backend's own step (sensing, the
    controller, the wheel servos, ``physics.substeps`` pymunk sub-steps), B vehicles."""
    rng = np.random.default_rng(0)
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    spec = RunSpec(World(), LinearController(), np.full(b, 0.05), 0.05)
    backend = make_backend("physics", spec)
    state = backend.step(backend.init(p0, rng), 1)  # compile / warm up
    t = time.perf_counter()
    backend.step(state, steps)
    return b * steps / (time.perf_counter() - t)


def plain_rate(b: int, steps: int) -> float:
    """The same servo and friction forces, computed and applied body by body."""
    w = World()
    p = w.physics
    rng = np.random.default_rng(0)
    space = pymunk.Space()
    half_d = 0.5 * w.vehicle.wheelbase
    bodies = []
    for _ in range(b):
        body = pymunk.Body(p.mass, p.mass * half_d**2)
        body.position = (float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
        body.angle = float(rng.uniform(-3, 3))
        bodies.append(body)
    space.add(*bodies)
    dt = 0.05 / p.substeps
    k = p.servo_gain * p.mass / (2 * dt)
    ctrl = LinearController()
    stim = w.stimulus
    t = time.perf_counter()
    for _ in range(steps):
        cmds = []
        for body in bodies:
            x, y = body.position
            c, s = np.cos(body.angle), np.sin(body.angle)
            sl = float(stim.value(np.array(x - 0.05 * s), np.array(y + 0.05 * c)))
            sr = float(stim.value(np.array(x + 0.05 * s), np.array(y - 0.05 * c)))
            cmds.append((max(ctrl.a * (ctrl.s0 - sl), 0.0), max(ctrl.a * (ctrl.s0 - sr), 0.0)))
        for _ in range(p.substeps):
            for body, (vl, vr) in zip(bodies, cmds):
                c, s = np.cos(body.angle), np.sin(body.angle)
                vx, vy = body.velocity
                om = body.angular_velocity
                v_long = vx * c + vy * s
                v_lat = -vx * s + vy * c
                fl = k * (vl - (v_long - om * half_d))
                fr = k * (vr - (v_long + om * half_d))
                g = -k * v_lat
                body.force = ((fl + fr) * c - 2 * g * s, (fl + fr) * s + 2 * g * c)
                body.torque = half_d * (fr - fl)
            space.step(dt)
    return b * steps / (time.perf_counter() - t)


def main() -> None:
    fast = batched_rate(1000, 100)
    plain = plain_rate(1000, 10)
    print(
        f"B=1000, 10 sub-steps: batched {fast / 1e6:.2f} M control-steps/s, "
        f"plain loop {plain / 1e6:.3f} M/s, speed-up {fast / plain:.1f}x"
    )
    base = None
    for b in (100, 1000, 10_000):
        r = batched_rate(b, max(10, 20_000 // b))
        cost = 1e6 / r  # microseconds per vehicle-step
        base = base or cost
        print(
            f"B={b:6d}: {r / 1e6:.2f} M control-steps/s, {cost:.2f} us per vehicle-step "
            f"({cost / base:.2f}x the B=100 cost per vehicle)"
        )


if __name__ == "__main__":
    main()
