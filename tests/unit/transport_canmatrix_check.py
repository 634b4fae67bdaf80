#!/usr/bin/python3
"""Independent DBC codec for transport_canmatrix_test: Debian's python3-canmatrix.

  transport_canmatrix_check.py encode DBC OUT.log OUT.json SEED
      random physical values for every signal of every message (multiplexed messages: a random
      multiplexor value, only its signals), encoded by canmatrix into a candump log; OUT.json
      holds, per log line, {"message": name, "values": {signal: physical value as canmatrix
      decodes the bytes}}.
  transport_canmatrix_check.py decode DBC IN.log OUT.json
      canmatrix decodes every frame of IN.log; OUT.json: per line {"message", "values"}.
"""
import json
import random
import sys
from decimal import Decimal

import canmatrix.formats


def load(path):
    return canmatrix.formats.loadp_flat(path)


def phys_of(decoded):
    out = {}
    for name, d in decoded.items():
        out[name] = float(d.phys_value) if not isinstance(d.phys_value, str) else float(d.raw_value)
    return out


def raw_range(sig):
    if sig.is_float:
        return None
    if sig.is_signed:
        return -(1 << (sig.size - 1)), (1 << (sig.size - 1)) - 1
    return 0, (1 << sig.size) - 1


def random_raw(sig, rng):
    if sig.is_float:
        return rng.uniform(-1000.0, 1000.0)
    lo, hi = raw_range(sig)
    return rng.randint(lo, hi)


def frame_text(frame, data):
    aid = frame.arbitration_id
    ident = ("%08X" % aid.id) if aid.extended else ("%03X" % aid.id)
    sep = "##0" if len(data) > 8 else "#"
    return ident + sep + bytes(data).hex().upper()


def encode(dbc, out_log, out_json, seed):
    rng = random.Random(int(seed))
    db = load(dbc)
    lines, expected = [], []
    t = 1700000000.000000
    for rep in range(20):
        for frame in db.frames:
            raw = {}
            mux_value = None
            for sig in frame.signals:
                if sig.multiplex == "Multiplexor":
                    values = sorted({s.mux_val for s in frame.signals if s.mux_val is not None})
                    mux_value = rng.choice(values)
                    raw[sig.name] = mux_value
            for sig in frame.signals:
                if sig.multiplex == "Multiplexor":
                    continue
                if sig.mux_val is not None and sig.mux_val != mux_value:
                    continue
                raw[sig.name] = random_raw(sig, rng)
            data = frame.encode(raw)
            t += 0.001
            lines.append("(%.6f) can0 %s" % (t, frame_text(frame, data)))
            decoded = frame.decode(data)
            expected.append({"message": frame.name,
                             "values": {k: v for k, v in phys_of(decoded).items() if k in raw}})
    with open(out_log, "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(out_json, "w") as f:
        json.dump(expected, f)


def decode(dbc, in_log, out_json):
    db = load(dbc)
    result = []
    for line in open(in_log):
        line = line.strip()
        if not line:
            continue
        frame_part = line.split()[2]
        ident, rest = frame_part.split("#", 1)
        if rest.startswith("#"):
            rest = rest[2:]
        value = int(ident, 16)
        extended = len(ident) == 8
        frame = None
        for fr in db.frames:
            if fr.arbitration_id.id == value and fr.arbitration_id.extended == extended:
                frame = fr
        if frame is None:
            result.append({"message": None, "values": {}})
            continue
        data = bytearray.fromhex(rest)
        result.append({"message": frame.name, "values": phys_of(frame.decode(data))})
    with open(out_json, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    if len(sys.argv) == 6 and sys.argv[1] == "encode":
        encode(*sys.argv[2:])
    elif len(sys.argv) == 5 and sys.argv[1] == "decode":
        decode(*sys.argv[2:])
    else:
        sys.stderr.write(__doc__)
        sys.exit(2)
