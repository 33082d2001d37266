"""The physics backend reads its bodies' state through pymunk.batch in one record per
body; `bvphys.sim.physics._state_columns` puts the record in the order x, y, theta, vx,
vy, omega whatever order this pymunk packs it in (7.4 puts ANGLE first). Checked here
on bodies set through pymunk's own per-body API with six distinct numbers each, so a
wrong column (or a layout taken as already in order) shows as a swapped number.
Deterministic."""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb

from bvphys.sim import physics


def test_a_state_record_reads_as_x_y_theta_vx_vy_omega():
    space = pymunk.Space()
    want = np.array([[1.5, -2.25, 0.75, 3.0, -4.5, 0.125], [-7.0, 8.5, -1.25, 0.5, 6.0, -2.0]])
    for x, y, th, vx, vy, om in want:
        body = pymunk.Body(1.0, 1.0)
        body.position = (x, y)
        body.angle = th
        body.velocity = (vx, vy)
        body.angular_velocity = om
        space.add(body)
    buf = pb.Buffer()
    pb.get_space_bodies(space, physics._STATE, buf)
    st = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(len(want), 6)
    cols = physics._state_columns()
    got = st if cols is None else st[:, cols]
    np.testing.assert_array_equal(got, want)
    # a layout taken as already in order is wrong wherever pymunk packs another order
    if cols is not None:
        assert not np.array_equal(st, want)
