#!/usr/bin/python3
"""BROAD table: runs `ecompass fuse` over the eight BROAD recordings and prints, per recording,
heading / inclination RMSE (deg, the dataset's protocol), the fraction of scored samples whose
heading error lies within 1 / 2 / 3 heading_sigma_deg, and how often ACCEL_DISTURBED /
MAG_DISTURBED were set on scored samples. With --loo it also prints the leave-one-out table:
for each recording, the grid point best on the other seven (mean heading RMSE), scored on it.

  tests/bench/broad_table.py --ecompass build/bin/ecompass --data /work/shared/data/broad
        [--filter ekf|ukf|kf] [--param NAME=VALUE ...] [--loo] [--jobs 2]

Data: BROAD (Laidig, Caruso, Cereatti, Seel, Data 6(7):72, 2021; CC BY 4.0), the eight
recordings of fusion/README.md as CSV (t_s, acc_*, gyr_*, mag_* in BROAD's IMU frame, truth
qw..qz rotating IMU vectors into ENU, movement). Protocol: q_err = q_est * q_gt^-1 (both IMU ->
ENU); heading error 2 atan(|z/w|), inclination 2 acos(sqrt(w^2 + z^2)); RMSE over movement = 1
with finite truth. Frames: body FRD = R_x(180 deg) * IMU; q_ENU<-I = q_ENU<-NED q q_FRD<-I.
Needs Debian's python3-numpy.
"""
import argparse
import concurrent.futures
import gzip
import itertools
import os
import subprocess
import sys
import tempfile

import numpy as np

TRIALS = [
    ('02', '02_undisturbed_slow_rotation_B'),
    ('06', '06_undisturbed_fast_rotation_A'),
    ('10', '10_undisturbed_slow_translation_A'),
    ('15', '15_undisturbed_fast_translation_A'),
    ('25', '25_disturbed_tapping_B'),
    ('28', '28_disturbed_stationary_magnet_A'),
    ('30', '30_disturbed_stationary_magnet_C'),
    ('34', '34_disturbed_attached_magnet_3cm'),
]
FLAG_ACCEL_DISTURBED = 0x4
FLAG_MAG_DISTURBED = 0x2

# Leave-one-out grid: the parameters a user would tune, each around its default (x 1/2, 1, 2).
LOO_GRID = {
    'accel_direction_noise_density': [0.005, 0.01, 0.02],
    'mag_heading_noise_density': [0.15, 0.3, 0.6],
    'accel_lowpass_tau_s': [1.5, 3.0, 6.0],
    'mag_gate_base_deg': [1.25, 2.5, 5.0],
}


def qmul(a, b):
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.stack([w1*w2 - x1*x2 - y1*y2 - z1*z2, w1*x2 + x1*w2 + y1*z2 - z1*y2,
                     w1*y2 - x1*z2 + y1*w2 + z1*x2, w1*z2 + x1*y2 - y1*x2 + z1*w2], 1)


def read_csv(path):
    opener = gzip.open if path.endswith('.gz') else open
    with opener(path, 'rt') as f:
        names = f.readline().strip().split(',')
        data = np.loadtxt(f, delimiter=',', ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def prepare(data_dir, work, name):
    """Writes the FRD input CSV once and returns (input path, truth dict)."""
    src = os.path.join(data_dir, name + '.csv.gz')
    if not os.path.exists(src):
        src = os.path.join(data_dir, name + '.csv')
    frd = os.path.join(work, name + '.frd.csv')
    truth_npz = os.path.join(work, name + '.truth.npz')
    if os.path.exists(frd) and os.path.exists(truth_npz):
        return frd, dict(np.load(truth_npz))
    d = read_csv(src)
    cols = ['t_s', 'acc_x', 'acc_y', 'acc_z', 'gyr_x', 'gyr_y', 'gyr_z', 'mag_x', 'mag_y', 'mag_z']
    out = np.stack([d[c] for c in cols], 1)
    for base in (1, 4, 7):  # IMU -> FRD: y -> -y, z -> -z
        out[:, base + 1:base + 3] *= -1
    tmp = frd + '.tmp'
    np.savetxt(tmp, out, delimiter=',', header=','.join(cols), comments='', fmt='%.6f')
    os.replace(tmp, frd)
    truth = {k: d[k] for k in ('t_s', 'qw', 'qx', 'qy', 'qz', 'movement')}
    np.savez(truth_npz, **truth)
    return frd, truth


def score(truth, out):
    n = len(truth['t_s'])
    if len(out['t_s']) != n:
        raise RuntimeError(f'output rows {len(out["t_s"])} != input rows {n}')
    gt = np.stack([truth[k] for k in ('qw', 'qx', 'qy', 'qz')], 1)
    q = np.stack([out[k] for k in ('qw', 'qx', 'qy', 'qz')], 1)
    q /= np.linalg.norm(q, axis=1)[:, None]
    q_enu_ned = np.repeat([[0.0, 2**-0.5, 2**-0.5, 0.0]], n, 0)
    q_frd_i = np.repeat([[0.0, 1.0, 0.0, 0.0]], n, 0)
    gt_conj = gt * np.array([1, -1, -1, -1])
    err = qmul(qmul(q_enu_ned, qmul(q, q_frd_i)), gt_conj)
    scored = (truth['movement'] > 0.5) & np.all(np.isfinite(gt), 1)
    if not np.all(np.isfinite(q[scored])):
        raise RuntimeError('non-finite output on scored samples')
    w, z = np.abs(err[scored, 0]), err[scored, 3]
    heading = np.degrees(2 * np.arctan(np.abs(z / np.maximum(w, 1e-12))))
    incl = np.degrees(2 * np.arccos(np.clip(np.sqrt(w**2 + z**2), 0, 1)))
    sigma = out['heading_sigma_deg'][scored]
    flags = out['flags'][scored].astype(np.int64)
    rms = lambda v: float(np.sqrt(np.mean(v**2)))
    return {
        'heading': rms(heading), 'inclination': rms(incl),
        'cover': [float(np.mean(heading <= k * sigma)) for k in (1, 2, 3)],
        'accel_flag': float(np.mean(flags & FLAG_ACCEL_DISTURBED > 0)),
        'mag_flag': float(np.mean(flags & FLAG_MAG_DISTURBED > 0)),
    }


def run_one(args, frd, truth, params, work, tag):
    out_path = os.path.join(work, f'{tag}.out.csv')
    cmd = [args.ecompass, 'fuse', '--input', frd, '--output', out_path, '--filter', args.filter]
    for p in params:
        cmd += ['--param', p]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(' '.join(cmd) + ' failed: ' + r.stderr.strip())
    res = score(truth, read_csv(out_path))
    os.remove(out_path)
    return res


def run_all(args, inputs, params, work, pool):
    futures = [pool.submit(run_one, args, frd, truth, params, work, f'{trial}_{os.getpid()}_{abs(hash(tuple(params)))}')
               for trial, (frd, truth) in inputs.items()]
    return {trial: f.result() for trial, f in zip(inputs, futures)}


def print_table(title, results):
    print(f'\n{title}')
    print('| trial | heading | inclination | within 1/2/3 sigma (%) | ACCEL_DISTURBED | MAG_DISTURBED |')
    print('|---|---|---|---|---|---|')
    for trial, r in results.items():
        c = '/'.join(f'{100 * x:.0f}' for x in r['cover'])
        print(f'| {trial} | {r["heading"]:.2f} | {r["inclination"]:.2f} | {c} | '
              f'{100 * r["accel_flag"]:.0f} % | {100 * r["mag_flag"]:.0f} % |')
    h = np.mean([r['heading'] for r in results.values()])
    i = np.mean([r['inclination'] for r in results.values()])
    print(f'| mean | {h:.2f} | {i:.2f} | | | |')


def leave_one_out(args, inputs, work, pool):
    names = list(LOO_GRID)
    grid = list(itertools.product(*LOO_GRID.values()))
    table = []
    for point in grid:
        params = args.param + [f'{n}={v}' for n, v in zip(names, point)]
        table.append(run_all(args, inputs, params, work, pool))
        print('.', end='', file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print('\nLeave-one-out over ' + ' x '.join(f'{n} {LOO_GRID[n]}' for n in names))
    print('| left out | chosen on the other seven | heading (left out) | inclination | defaults\' heading |')
    print('|---|---|---|---|---|')
    default_index = grid.index(tuple(v[1] for v in LOO_GRID.values()))
    loo_h, loo_i = [], []
    for trial in inputs:
        others = [t for t in inputs if t != trial]
        best = min(range(len(grid)), key=lambda g: np.mean([table[g][t]['heading'] for t in others]))
        r = table[best][trial]
        loo_h.append(r['heading'])
        loo_i.append(r['inclination'])
        chosen = ', '.join(f'{n}={v}' for n, v in zip(names, grid[best]))
        print(f'| {trial} | {chosen} | {r["heading"]:.2f} | {r["inclination"]:.2f} | '
              f'{table[default_index][trial]["heading"]:.2f} |')
    print(f'| mean | | {np.mean(loo_h):.2f} | {np.mean(loo_i):.2f} | '
          f'{np.mean([table[default_index][t]["heading"] for t in inputs]):.2f} |')


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--ecompass', default='build/bin/ecompass')
    ap.add_argument('--data', default='/work/shared/data/broad')
    ap.add_argument('--filter', default='ekf')
    ap.add_argument('--param', action='append', default=[], help='NAME=VALUE passed to fuse --param')
    ap.add_argument('--trials', default='', help='comma-separated subset, e.g. 02,28')
    ap.add_argument('--loo', action='store_true')
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--work', default=os.path.join(tempfile.gettempdir(), 'ecompass_broad_table'))
    args = ap.parse_args()
    if args.loo and args.filter == 'kf':
        ap.error('--loo tunes parameters of the EKF/UKF (LOO_GRID), which the KF does not read')
    os.makedirs(args.work, exist_ok=True)
    wanted = set(args.trials.split(',')) if args.trials else None
    inputs = {t: prepare(args.data, args.work, n) for t, n in TRIALS if wanted is None or t in wanted}
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        results = run_all(args, inputs, args.param, args.work, pool)
        extra = ' '.join(args.param)
        print_table(f'ecompass fuse --filter {args.filter} {extra}'.strip() + ' (deg; BROAD protocol)', results)
        if args.loo:
            leave_one_out(args, inputs, args.work, pool)


if __name__ == '__main__':
    main()
