#!/usr/bin/python3
"""Convert NOAA's WMM .COF coefficient file into GeographicLib's magnetic-model format.

  cof_to_geographiclib.py WMM2025.COF OUTDIR [NAME]

writes OUTDIR/NAME.wmm (text metadata) and OUTDIR/NAME.wmm.cof (binary coefficients), NAME
defaulting to wmm2025. GeographicLib's layout (MagneticModel, SphericalEngine::coeff::readcoeffs):
the 8-character model ID, then for the main field and for its secular variation: int32 N, int32 M,
then the cosine coefficients C[n][m] (m-major: for m = 0..M, n = m..N) and the sine coefficients
S[n][m] (m = 1..M, n = m..N) as little-endian doubles. Units: nT and nT/year; Schmidt
semi-normalised, as in the COF file, so values are copied unchanged.

The World Magnetic Model is a product of NOAA NCEI and the British Geological Survey and is in
the public domain.
"""
import struct
import sys


def read_cof(path):
    g, h, gd, hd = {}, {}, {}, {}
    with open(path) as f:
        header = f.readline().split()
        epoch = float(header[0])
        for line in f:
            parts = line.split()
            if not parts or parts[0].startswith('9999'):
                break
            n, m = int(parts[0]), int(parts[1])
            g[n, m], h[n, m], gd[n, m], hd[n, m] = (float(x) for x in parts[2:6])
    nmax = max(n for n, _ in g)
    return epoch, header[1], header[2], nmax, g, h, gd, hd


def pack(nmax, c, s):
    out = struct.pack('<ii', nmax, nmax)
    cos = [c.get((n, m), 0.0) for m in range(nmax + 1) for n in range(m, nmax + 1)]
    sin = [s.get((n, m), 0.0) for m in range(1, nmax + 1) for n in range(m, nmax + 1)]
    return out + struct.pack('<%dd' % len(cos), *cos) + struct.pack('<%dd' % len(sin), *sin)


def main():
    if len(sys.argv) not in (3, 4):
        print(__doc__)
        return 2
    src, outdir = sys.argv[1], sys.argv[2]
    name = sys.argv[3] if len(sys.argv) == 4 else 'wmm2025'
    epoch, model, release, nmax, g, h, gd, hd = read_cof(src)
    g[0, 0] = 0.0  # GeographicLib requires a zero degree-0 term
    gd[0, 0] = 0.0
    ident = 'WMM2025A'
    assert len(ident) == 8
    meta = f"""WMMF-1
# World Magnetic Model 2025, NOAA NCEI / BGS. Public domain.
# Converted from NOAA's {model} COF file (release {release}) by deploy/wmm/cof_to_geographiclib.py.
Name            {name}
Description     World Magnetic Model 2025, NOAA NCEI / BGS
URL             https://www.ncei.noaa.gov/products/world-magnetic-model
Publisher       National Oceanic and Atmospheric Administration (NCEI) and British Geological Survey
ReleaseDate     {release}
ConversionDate  2026-12-13
DataVersion     1
Radius          6371200
NumModels       1
Epoch           {epoch:.1f}
DeltaEpoch      5
MinTime         {epoch:.1f}
MaxTime         {epoch + 5:.1f}
MinHeight       -1000
MaxHeight       850000
Normalization   Schmidt
ID              {ident}
"""
    with open(f'{outdir}/{name}.wmm', 'w') as f:
        f.write(meta)
    with open(f'{outdir}/{name}.wmm.cof', 'wb') as f:
        f.write(ident.encode('ascii'))
        f.write(pack(nmax, g, h))
        f.write(pack(nmax, gd, hd))
    return 0


if __name__ == '__main__':
    sys.exit(main())
