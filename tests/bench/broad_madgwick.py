#!/usr/bin/python3
"""Madgwick's filter on the eight BROAD recordings, with the gyroscope as recorded and with its
bias removed: why trial 06's reference figure (1.77 deg) is not a target for a filter that
estimates the gyro bias (fusion/README.md, issue 11, session 18).

  tests/bench/broad_madgwick.py --data /work/shared/data/broad [--trials 06,30] [--beta 0.12]

Prints, per recording, heading / inclination RMSE (deg, BROAD's protocol, as broad_table.py) of
  - Madgwick's MARG gradient-descent filter as BROAD ran it for its published figures (beta 0.12,
    started from the first accelerometer and magnetometer sample), with the gyro as recorded;
  - the same with the gyro's bias removed: the mean gyro reading over the samples before the
    first scored motion (the sensor lies still there) subtracted from every reading. Our filters
    estimate that bias (at rest and from the field); Madgwick's has no bias state;
  - the same with the bias reversed (twice the bias subtracted): a sensor like this one with the
    opposite bias.

The filter (S. Madgwick, "An efficient orientation filter for inertial and inertial/magnetic
sensor arrays", 2010): q (sensor -> earth, earth x magnetic north, z up) follows
dq/dt = q (x) (0, w) / 2 - beta grad / |grad|, grad = J_a^T f_a + J_m^T f_m, with
f(q) = R(q)^T d - s for each sensor s (unit) and its earth reference d: up for the accelerometer,
b = [|h_xy|, 0, h_z] / 2 for the magnetometer, h = R(q) m the measured field in the earth frame.
The factor 1/2 is that of the widely used reference C implementation (x-io MadgwickAHRS, whose
`_2bx` is |h_xy| where 2 b_x is meant), which BROAD ran: with it the published figures are
reproduced to the printed digit; with the report's full-length b they are not (06 2.01, 30 2.77).
Our own code, from the formulas. Needs Debian's python3-numpy; a few seconds per recording.
"""
import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from broad_table import TRIALS, qmul, read_csv  # noqa: E402

FS = 285.714  # Hz, BROAD's sampling rate
PUBLISHED = {'02': (1.26, 0.80), '06': (1.77, 1.48), '10': (1.71, 3.13), '15': (11.41, 4.62),
             '25': (2.76, 2.78), '28': (7.46, 3.70), '30': (1.81, 5.26), '34': (4.25, 3.29)}


def rotate_to_sensor(q, d):
    """R(q)^T d and its partial derivatives with respect to (w, x, y, z) of q, for
    R(q) v = v (1 - 2 u.u) + 2 u (u.v) + 2 w (u x v), u = (x, y, z): the rotation matrix with its
    diagonal written as 1 - 2 (the other two squares), the form the report and the reference code
    differentiate. (Written as v (w^2 - u.u) + ..., equal for a unit q, its gradient gains a part
    along q that changes the normalised step: 06 then scores 6.65 deg instead of 1.77.)"""
    w, ux, uy, uz = q
    dx, dy, dz = d
    ud = ux * dx + uy * dy + uz * dz
    cx, cy, cz = uy * dz - uz * dy, uz * dx - ux * dz, ux * dy - uy * dx  # u x d
    s = 1.0 - 2 * (ux * ux + uy * uy + uz * uz)
    value = (dx * s + 2 * ux * ud - 2 * w * cx, dy * s + 2 * uy * ud - 2 * w * cy,
             dz * s + 2 * uz * ud - 2 * w * cz)
    jw = (-2 * cx, -2 * cy, -2 * cz)
    cols = [jw]
    u = (ux, uy, uz)
    for k in range(3):
        e = [0.0, 0.0, 0.0]
        e[k] = 1.0
        ek_x_d = (e[1] * dz - e[2] * dy, e[2] * dx - e[0] * dz, e[0] * dy - e[1] * dx)
        cols.append(tuple(-4 * u[k] * (dx, dy, dz)[i] + 2 * e[i] * ud + 2 * u[i] * d[k]
                          - 2 * w * ek_x_d[i] for i in range(3)))
    return value, cols


def unit(v):
    n = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    return (v[0] / n, v[1] / n, v[2] / n)


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def initial_orientation(acc, mag):
    """Sensor -> earth (x north, y west, z up) from one accelerometer and magnetometer sample."""
    z = unit(acc)            # up, in sensor coordinates
    y = unit(cross(z, mag))  # up x north = west
    x = cross(y, z)          # north
    r = np.array([x, y, z])  # rows: the earth axes in sensor coordinates -> sensor to earth
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    v = [math.sqrt(max(0.0, 1 + r[i, i] - r[(i + 1) % 3, (i + 1) % 3] - r[(i + 2) % 3, (i + 2) % 3])) / 2
         for i in range(3)]
    v[0] = math.copysign(v[0], r[2, 1] - r[1, 2])
    v[1] = math.copysign(v[1], r[0, 2] - r[2, 0])
    v[2] = math.copysign(v[2], r[1, 0] - r[0, 1])
    return [w, *v]


def madgwick(acc, gyr, mag, beta):
    n = len(acc)
    dt = 1.0 / FS
    q = initial_orientation(acc[0], mag[0])
    out = np.empty((n, 4))
    for i in range(n):
        gx, gy, gz = gyr[i]
        w, x, y, z = q
        dq = [0.5 * (-x * gx - y * gy - z * gz), 0.5 * (w * gx + y * gz - z * gy),
              0.5 * (w * gy - x * gz + z * gx), 0.5 * (w * gz + x * gy - y * gx)]
        a, m = unit(acc[i]), unit(mag[i])
        # The measured field in the earth frame: R(q) m = R(q*)^T m.
        h, _ = rotate_to_sensor((w, -x, -y, -z), m)
        b = (0.5 * math.hypot(h[0], h[1]), 0.0, 0.5 * h[2])
        grad = [0.0, 0.0, 0.0, 0.0]
        for d, s in (((0.0, 0.0, 1.0), a), (b, m)):
            value, cols = rotate_to_sensor(q, d)
            f = (value[0] - s[0], value[1] - s[1], value[2] - s[2])
            for k in range(4):
                grad[k] += cols[k][0] * f[0] + cols[k][1] * f[1] + cols[k][2] * f[2]
        norm = math.sqrt(sum(g * g for g in grad))
        if norm > 0:
            for k in range(4):
                dq[k] -= beta * grad[k] / norm
        q = [q[k] + dq[k] * dt for k in range(4)]
        qn = math.sqrt(sum(c * c for c in q))
        q = [c / qn for c in q]
        out[i] = q
    return out


def score(d, q_nwu):
    """BROAD's protocol on sensor -> earth (x north, z up) quaternions."""
    n = len(q_nwu)
    s = 2 ** -0.5
    q_enu = qmul(np.repeat([[s, 0.0, 0.0, s]], n, 0), q_nwu)  # +90 deg about up: north -> ENU's y
    gt = np.stack([d[k] for k in ('qw', 'qx', 'qy', 'qz')], 1)
    err = qmul(q_enu, gt * np.array([1, -1, -1, -1]))
    scored = (d['movement'] > 0.5) & np.all(np.isfinite(gt), 1)
    w, z = np.abs(err[scored, 0]), err[scored, 3]
    heading = np.degrees(2 * np.arctan(np.abs(z / np.maximum(w, 1e-12))))
    incl = np.degrees(2 * np.arccos(np.clip(np.sqrt(w ** 2 + z ** 2), 0, 1)))
    return float(np.sqrt(np.mean(heading ** 2))), float(np.sqrt(np.mean(incl ** 2)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--data', default='/work/shared/data/broad')
    ap.add_argument('--trials', default='', help='comma-separated subset, e.g. 06,30')
    ap.add_argument('--beta', type=float, default=0.12)
    args = ap.parse_args()
    wanted = set(args.trials.split(',')) if args.trials else None
    print(f'Madgwick MARG, beta {args.beta} (deg, BROAD protocol; bias: mean gyro before the first motion)')
    print('| trial | published | gyro as recorded | gyro bias removed | bias reversed | bias (deg/s, x y z) |')
    print('|---|---|---|---|---|---|')
    for trial, name in TRIALS:
        if wanted is not None and trial not in wanted:
            continue
        path = os.path.join(args.data, name + '.csv.gz')
        d = read_csv(path if os.path.exists(path) else path[:-3])
        acc = np.stack([d['acc_x'], d['acc_y'], d['acc_z']], 1)
        gyr = np.stack([d['gyr_x'], d['gyr_y'], d['gyr_z']], 1)
        mag = np.stack([d['mag_x'], d['mag_y'], d['mag_z']], 1)
        still = np.arange(len(acc)) < np.argmax(d['movement'] > 0.5)
        if not still.any():
            raise SystemExit(f'{name}: no samples before the first motion to take the bias from')
        bias = gyr[still].mean(0)
        rows = [score(d, madgwick(acc.tolist(), g.tolist(), mag.tolist(), args.beta))
                for g in (gyr, gyr - bias, gyr - 2 * bias)]
        pub = PUBLISHED[trial]
        print(f'| {trial} | {pub[0]:.2f} / {pub[1]:.2f} | {rows[0][0]:.2f} / {rows[0][1]:.2f} | '
              f'{rows[1][0]:.2f} / {rows[1][1]:.2f} | {rows[2][0]:.2f} / {rows[2][1]:.2f} | {" ".join(f"{v:+.2f}" for v in np.degrees(bias))} |',
              flush=True)


if __name__ == '__main__':
    main()
