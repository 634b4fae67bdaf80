#!/usr/bin/python3
"""BROAD residuals: what each sensor's error looks like in each recording, against the truth,
independent of any filter (fusion/README.md, "Session 15").

Per recording it prints:
- the magnetometer's heading error: the measured field rotated into the world with the TRUE
  attitude, its horizontal angle from the one it had in the first 10 s at rest (so the
  recording's own declination and the maker's calibration at rest count as zero), mean and RMS
  over the samples at rest, moving at most 1 rad/s and moving faster;
- how much the recording turns about the vertical: net and total yaw (deg, from the gyro
  rotated with the true attitude);
- `ecompass fuse` with the magnetometer's heading weight taken away
  (mag_heading_noise_density=3, in effect gyro-only after the initial alignment), heading RMSE
  by the BROAD protocol, with the gyroscope as recorded and with each body axis' rate scaled by
  --gyro-scale (FRD x,y,z, percent, e.g. 0,0,-0.4: the rate divided by 1 + s/100).

  tests/bench/broad_residuals.py [--ecompass build/bin/ecompass] [--data DIR]
        [--gyro-scale X,Y,Z] [--trials 06,30]

Needs Debian's python3-numpy; uses broad_table.py beside it for the data and the protocol.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import broad_table as bt  # noqa: E402

COLS = ['t_s', 'acc_x', 'acc_y', 'acc_z', 'gyr_x', 'gyr_y', 'gyr_z', 'mag_x', 'mag_y', 'mag_z']


def rotation_matrices(q):
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], 1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], 1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1)], 1)


def sensor_residuals(raw):
    """Magnetometer heading error by motion class, and the yaw turned, from the raw recording."""
    q = np.stack([raw[k] for k in ('qw', 'qx', 'qy', 'qz')], 1)
    ok = np.all(np.isfinite(q), 1)
    rot = rotation_matrices(np.where(ok[:, None], q, [1.0, 0.0, 0.0, 0.0]))
    mag = np.stack([raw['mag_x'], raw['mag_y'], raw['mag_z']], 1)
    gyr = np.stack([raw['gyr_x'], raw['gyr_y'], raw['gyr_z']], 1)
    world = np.einsum('nij,nj->ni', rot, mag)  # ENU
    angle = np.degrees(np.arctan2(world[:, 0], world[:, 1]))
    t, moving = raw['t_s'], raw['movement'] > 0.5
    first_rest = ok & ~moving & (t < t[0] + 10)
    if not np.any(first_rest):
        first_rest = ok & ~moving
    ref = np.degrees(np.angle(np.mean(np.exp(1j * np.radians(angle[first_rest])))))
    err = (angle - ref + 180) % 360 - 180
    rate = np.linalg.norm(gyr, axis=1)
    classes = {'rest': ok & ~moving, 'slow': ok & moving & (rate <= 1.0),
               'fast': ok & moving & (rate > 1.0)}
    out = {}
    for name, sel in classes.items():
        e = err[sel]
        out[name] = (float(np.mean(e)), float(np.sqrt(np.mean(e**2)))) if e.size else (np.nan, np.nan)
    yaw_rate = np.where(ok, np.einsum('nj,nj->n', rot[:, 2, :], gyr), 0.0)
    dt = float(np.median(np.diff(t)))
    out['net_yaw'] = float(np.degrees(np.sum(yaw_rate) * dt))
    out['total_yaw'] = float(np.degrees(np.sum(np.abs(yaw_rate)) * dt))
    return out


def gyro_only_heading(args, frd, truth, scale_percent, work, tag):
    d = bt.read_csv(frd)
    data = np.stack([d[c] for c in COLS], 1)
    data[:, 4:7] /= 1.0 + np.asarray(scale_percent) / 100.0
    path = os.path.join(work, f'{tag}.in.csv')
    np.savetxt(path, data, delimiter=',', header=','.join(COLS), comments='', fmt='%.6f')
    out = os.path.join(work, f'{tag}.out.csv')
    cmd = [args.ecompass, 'fuse', '--input', path, '--output', out,
           '--param', 'mag_heading_noise_density=3']
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(' '.join(cmd) + ' failed: ' + r.stderr.strip())
    heading = bt.score(truth, bt.read_csv(out))['heading']
    os.remove(path)
    os.remove(out)
    return heading


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--ecompass', default='build/bin/ecompass')
    ap.add_argument('--data', default='/work/shared/data/broad')
    ap.add_argument('--gyro-scale', default='0,0,-0.4')
    ap.add_argument('--trials', default='')
    ap.add_argument('--work', default=os.path.join(tempfile.gettempdir(), 'ecompass_broad_table'))
    args = ap.parse_args()
    scale = [float(v) for v in args.gyro_scale.split(',')]
    if len(scale) != 3:
        ap.error('--gyro-scale takes three values X,Y,Z (percent)')
    os.makedirs(args.work, exist_ok=True)
    wanted = set(args.trials.split(',')) if args.trials else None
    print('magnetometer heading error with the true attitude, mean / RMS (deg); yaw turned (deg); '
          f'gyro-only heading RMSE (deg) as recorded and scaled by {args.gyro_scale} %')
    print('| trial | at rest | moving <= 1 rad/s | moving faster | net / total yaw | gyro-only | '
          'gyro-only scaled |')
    print('|---|---|---|---|---|---|---|')
    for trial, name in bt.TRIALS:
        if wanted is not None and trial not in wanted:
            continue
        src = os.path.join(args.data, name + '.csv.gz')
        raw = bt.read_csv(src if os.path.exists(src) else os.path.join(args.data, name + '.csv'))
        res = sensor_residuals(raw)
        frd, truth = bt.prepare(args.data, args.work, name)
        plain = gyro_only_heading(args, frd, truth, [0, 0, 0], args.work, f'res_{trial}_plain')
        scaled = gyro_only_heading(args, frd, truth, scale, args.work, f'res_{trial}_scaled')
        cell = lambda c: f'{res[c][0]:.2f} / {res[c][1]:.2f}'
        print(f'| {trial} | {cell("rest")} | {cell("slow")} | {cell("fast")} | '
              f'{res["net_yaw"]:.0f} / {res["total_yaw"]:.0f} | {plain:.2f} | {scaled:.2f} |')


if __name__ == '__main__':
    main()
