"""Writes external-arrays-in-when.csv from a port of ModelicaRandom.c's
ModelicaRandom_xorshift64star (MSL 4.1.0 Resources/C-Sources)."""
import csv
import struct

M64 = (1 << 64) - 1


def xorshift64star(s32):
    x = struct.unpack("<Q", struct.pack("<ii", *s32))[0]
    x ^= x >> 12
    x = (x ^ (x << 25)) & M64
    x ^= x >> 27
    x = (x * 2685821657736338717) & M64
    out = list(struct.unpack("<ii", struct.pack("<Q", x)))
    signed = struct.unpack("<q", struct.pack("<Q", x))[0]
    return signed * 5.42101086242752217004e-20 + 0.5, out


state = [42, 7]
r, _ = xorshift64star(state)  # the initial equation reads pre(state)
values = []  # r after each sample at 0.1 k
s = state
for k in range(5):
    r_k, s = xorshift64star(s)
    values.append(r_k)
rows = []
for i in range(12):
    t = round(0.05 * i, 10)
    n = int(round(t * 1e6)) // 100000  # samples at 0.1, 0.2, ... up to t
    v = r if n == 0 else values[n - 1]
    rows.append((t, v))
with open(__file__.replace(".py", ".csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["time", "r", "twice", "m"])
    for t, v in rows:
        w.writerow([repr(t), repr(v), repr(2 * v), repr(10 * r)])
