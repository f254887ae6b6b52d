"""Throughput of Gabor noise evaluation, against the paper's algorithm measured in the same run.

    python benchmarks/bench_gabor.py [--size 1024] [--random 200000] [--isotropy 0 1] [--repeat 5]
                                     [--varying 4000]

For uv (plain, and "uv+J" with a constant sheared Jacobian of det 1.71: two impulse-density
levels per sample), solid and surface noise, unfiltered and filtered, on 1 and 2 threads, for a coherent
size x size grid (a texture-like sweep; 32 samples per period) and for random points, it prints
samples/s and three ratios measured here and now (these machines are shared and noisy; an
absolute rate alone means little):

  vs base   ours on 1 thread / the straightforward scalar implementation of Lagae et al. 2009
            (Poisson process, 64 impulses per kernel, per-cell LCG, libm, 3^d cells; 2D for uv,
            3D for solid and surface), compiled into the same module
  filter    filtered time / unfiltered time (same samples, 1 thread)
  2 thr     2-thread rate / 1-thread rate
  mach      the same ratio for pure arithmetic (_verify.scaling_probe: register-resident
            multiply-adds through the same threads and chunks, no memory traffic), timed in the
            same interleaved rounds as the row: what this machine's two cores gave at that moment
  busy      CPU time / wall time of the row's best 2-thread run: how many of the two threads were
            working on average (2.00 = no serial part, no idle worker). Other load on the machine
            slows the CPU time with the wall time, so this reads the same when rates do not

Then, for surface noise whose frequency follows a field taken at each impulse (a ramp x1 -> x4,
GaborNoise.varying), "cost": its time over the same noise at a constant frequency F0 (1 thread);
"vs m.": over the same noise with constant parameters at each sample's own frequency ("matched":
the samples in 16 bins of the field, each evaluated at its bin's frequency, since finer noise on
the same samples costs more without any field); and its 2-thread ratio; then the same for an
isotropy ramp 0 -> 1, a bandwidth ramp 0.5 -> 2 octaves (matched: at each sample's own bandwidth)
and a direction field turning 90 degrees, taken at each impulse, at a constant frequency. It also prints the amplitude statistics of both on the random points (equal or better quality
is the condition for a fair speed comparison). The best of --repeat runs is kept, and the
runs of one row's four timings (unfiltered and filtered, 1 and 2 threads) are interleaved, so
that a burst of other load on the machine slows one run of each rather than every run of one
and skews a ratio; the 2-thread ratio is still the most sensitive to such load.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import noisepaint as nzp
from noisepaint import _verify, analysis

F0 = 32.0
PROBE_SAMPLES = 1 << 19  # about 40 ms of pure arithmetic on one core here


def elapsed(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def best_time(fn, repeat):
    return min(elapsed(fn) for _ in range(repeat))


def best_times(fns, repeat):
    """The best time of each of `fns` (a dict) over `repeat` rounds, each round running every one,
    and the process's CPU time during that best run."""
    best = {key: float("inf") for key in fns}
    cpu = {key: 0.0 for key in fns}
    for _ in range(repeat):
        for key, fn in fns.items():
            c = time.process_time()
            t = elapsed(fn)
            c = time.process_time() - c
            if t < best[key]:
                best[key], cpu[key] = t, c
    return best, cpu


def sample_sets(size, n_random, rng):
    ys, xs = np.mgrid[0:size, 0:size]
    grid2 = np.c_[(xs.ravel() + 0.5) / size, (ys.ravel() + 0.5) / size]
    spacing = 1.0 / size
    rand2 = rng.random((n_random, 2)) * 64.0
    sets = {}
    for name, p2 in (("grid", grid2), ("random", rand2)):
        n = len(p2)
        p3 = np.c_[p2, np.full(n, 0.37)]
        if name == "random":
            p3[:, 2] = rng.random(n) * 64.0
        # footprints: on the grid, about one grid step, varying smoothly from sample to sample as
        # a perspective view's do (size 0.5-2x, stretch up to 3:1, turning); random points:
        # random shapes of that size. Either way every sample has its own footprint.
        if name == "grid":
            u, v = p2[:, 0], p2[:, 1]
            size = spacing * (0.5 + 1.5 * v)
            stretch = 1.0 + 2.0 * u
            ang = 3.0 * u + 2.0 * v
            c, s_ = np.cos(ang), np.sin(ang)
            f2 = np.empty((n, 2, 2))
            f2[:, 0, 0], f2[:, 0, 1] = c * size * stretch, -s_ * size
            f2[:, 1, 0], f2[:, 1, 1] = s_ * size * stretch, c * size
        else:
            f2 = rng.normal(0.0, spacing, (n, 2, 2))
        f3 = np.concatenate([f2, np.zeros((n, 1, 2))], axis=1)
        sets[name] = dict(p2=p2, p3=p3, f2=f2, f3=f3, normals=np.tile([0.0, 0.0, 1.0], (n, 1)),
                          jac=np.tile([[1.7, 0.6], [-0.3, 0.9]], (n, 1, 1)),
                          dirs=np.tile([1.0, 0.3, 0.0], (n, 1)))
    return sets


def run(args):
    rng = np.random.default_rng(0)
    sets = sample_sets(args.size, args.random, rng)
    print(f"# noisepaint bench_gabor  F0={F0:g} bandwidth=1  grid {args.size}^2 over [0,1]^2, "
          f"{args.random} random points  ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)")
    # the baseline, one thread, on a subset (it is slow)
    base = {}
    for name, s in sets.items():
        k = min(len(s["p2"]), args.baseline_samples)
        for dim, key in ((2, "p2"), (3, "p3")):
            pts = np.ascontiguousarray(s[key][:k])
            for iso in args.isotropy:
                t = best_time(lambda: _verify.lagae2009(pts, F0, 1.0, 0.0, bool(iso), 64.0, 0, 1), args.repeat)
                base[(name, dim, iso)] = k / t
    print(f"{'domain':8s} {'iso':>3s} {'set':6s} {'mode':10s} {'1 thr':>10s} {'2 thr':>10s} "
          f"{'base':>10s} {'vs base':>8s} {'filter':>7s} {'2 thr':>6s} {'mach':>5s} {'busy':>5s}")
    for iso in args.isotropy:
        noise = nzp.GaborNoise(frequency=F0, isotropy=float(iso))
        for domain in ("uv", "uv+J", "solid", "surface"):
            for name, s in sets.items():
                n = len(s["p2"])
                dirs = None if iso == 1 else s["dirs"]
                calls = {
                    "uv": lambda fp, t: noise.uv(s["p2"], footprints=s["f2"] if fp else None, threads=t),
                    # a sheared, stretched map, |det J| = 1.71: two impulse-density levels per sample
                    "uv+J": lambda fp, t: noise.uv(s["p2"], jacobians=s["jac"], footprints=s["f2"] if fp else None,
                                                   threads=t),
                    "solid": lambda fp, t: noise.solid(s["p3"], footprints=s["f3"] if fp else None, threads=t),
                    "surface": lambda fp, t: noise.surface(s["p3"], s["normals"], dirs,
                                                           footprints=s["f3"] if fp else None, threads=t),
                }
                fn = calls[domain]
                runs = {(fp, t): (lambda fp=fp, t=t: fn(fp, t)) for fp in (False, True) for t in (1, 2)}
                for t in (1, 2):
                    runs[("probe", t)] = lambda t=t: _verify.scaling_probe(PROBE_SAMPLES, t)
                times, cpu = best_times(runs, args.repeat)
                mach = times[("probe", 1)] / times[("probe", 2)]
                b = base[(name, 2 if domain.startswith("uv") else 3, iso)]
                for fp in (False, True):
                    r1, r2 = n / times[(fp, 1)], n / times[(fp, 2)]
                    print(f"{domain:8s} {iso:3g} {name:6s} {'filtered' if fp else 'unfiltered':10s} "
                          f"{r1 / 1e6:8.2f} M {r2 / 1e6:8.2f} M {b / 1e6:8.3f} M {r1 / b:8.1f} "
                          f"{times[(True, 1)] / times[(False, 1)]:7.2f} {r2 / r1:6.2f} {mach:5.2f} "
                          f"{cpu[(fp, 2)] / times[(fp, 2)]:5.2f}")
    varying_rows(sets, args)
    # quality on random points: ours (default impulses) against the baseline
    p2, p3 = sets["random"]["p2"], sets["random"]["p3"]
    print("\n# amplitude statistics on the random points")
    for iso in args.isotropy:
        noise = nzp.GaborNoise(frequency=F0, isotropy=float(iso))
        rows = [
            ("uv    ours (24, stratified)", noise.uv(p2)),
            ("uv    baseline (64, Poisson)", _verify.lagae2009(p2, F0, 1.0, 0.0, bool(iso), 64.0, 0, None)),
            ("solid ours (16, stratified)", noise.solid(p3)),
            ("solid baseline (64, Poisson)", _verify.lagae2009(p3, F0, 1.0, 0.0, bool(iso), 64.0, 0, None)),
        ]
        for label, values in rows:
            st = analysis.amplitude_stats(values)
            print(f"iso {iso:g}  {label:29s} skew {st['skewness']:+.4f}  excess kurtosis "
                  f"{st['excess_kurtosis']:+.4f}  KS {st['ks']:.4f}")


def matched_runs(values, make, bins=16):
    """The same noise with constant parameters, sample by sample: the samples split into `bins`
    log-spaced bins of their own parameter `values` (the field there), each bin evaluated by the
    constant noise `make(value)` at its bin's geometric centre. Returns (noises, index sets) for
    matched_time; what a texture of those local frequencies costs without a field."""
    edges = np.geomspace(values.min(), values.max() * (1 + 1e-9), bins + 1)
    which = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, bins - 1)
    parts = [np.flatnonzero(which == b) for b in range(bins)]
    return [(make(float(np.sqrt(edges[b] * edges[b + 1]))), idx) for b, idx in enumerate(parts) if len(idx)]


def matched_time(parts, p3, normals, dirs, f3):
    for noise, idx in parts:
        noise.surface(p3[idx], normals[idx], None if dirs is None else dirs[idx],
                      footprints=None if f3 is None else f3[idx], threads=1)


def varying_rows(sets, args):
    """Surface noise whose frequency follows a field taken at each impulse (GaborNoise.varying):
    a ramp x1 -> x4 across the samples, against the same noise at a constant frequency, on the
    first --varying samples of each set (it is slow)."""
    from noisepaint.noise.gabor import width_factor
    from noisepaint.paramfields import DirectionVoxels, VoxelGrid

    print(f"\n# varying frequency: a ramp x1 -> x4 along x, taken at each impulse, surface noise, "
          f"{args.varying} samples per set")
    print("  const: the noise at the constant frequency F0; matched: each sample at its own F0 s(x), constant "
          "(16 bins of s); cost, vs m.: varying time over theirs")
    print(f"{'iso':>3s} {'set':6s} {'mode':10s} {'const':>10s} {'matched':>10s} {'varying':>10s} {'cost':>6s} "
          f"{'vs m.':>6s} {'2 thr':>6s}")
    for iso in args.isotropy:
        noise = nzp.GaborNoise(frequency=F0, isotropy=float(iso))
        for name, s in sets.items():
            k = min(args.varying, len(s["p3"]))
            p3, normals = s["p3"][:k], s["normals"][:k]
            dirs = None if iso == 1 else s["dirs"][:k]
            lo, hi = p3.min(axis=0) - 0.2, p3.max(axis=0) + 0.2
            width = hi[0] - lo[0]
            scale = lambda q: 1.0 + 3.0 * (q[:, 0] - lo[0]) / width  # noqa: E731
            ramp = VoxelGrid.from_function(scale, lo, hi, max(width / 64, (hi - lo).prod() ** (1 / 3) / 128),
                                           reach=noise.field_reach())
            parts = matched_runs(scale(p3), lambda v: nzp.GaborNoise(frequency=F0 * v, isotropy=float(iso)))
            for fp in (False, True):
                f3 = s["f3"][:k] if fp else None
                runs = {
                    "const": lambda: noise.surface(p3, normals, dirs, footprints=f3, threads=1),
                    "matched": lambda: matched_time(parts, p3, normals, dirs, f3),
                    ("varying", 1): lambda: noise.varying(p3, normals, dirs, f3, field=ramp, threads=1),
                    ("varying", 2): lambda: noise.varying(p3, normals, dirs, f3, field=ramp, threads=2),
                }
                times, _ = best_times(runs, max(1, args.repeat // 2))
                r_const, r_match = k / times["const"], k / times["matched"]
                r1, r2 = k / times[("varying", 1)], k / times[("varying", 2)]
                print(f"{iso:3g} {name:6s} {'filtered' if fp else 'unfiltered':10s} {r_const / 1e6:8.3f} M "
                      f"{r_match / 1e6:8.3f} M {r1 / 1e6:8.3f} M {r_const / r1:6.1f} {r_match / r1:6.1f} "
                      f"{r2 / r1:6.2f}")

    # fields of the other parameters, at a constant frequency: an isotropy ramp, a bandwidth ramp,
    # an orientation field (directions taken where each impulse lies)
    print(f"\n# other fields taken at each impulse, surface noise of isotropy 0, {args.varying} samples per set: "
          "isotropy 0 -> 1, bandwidth 0.5 -> 2 octaves along x; orientation: a direction turning 90 degrees")
    print("  matched: the bandwidth ramp's samples each at their own bandwidth, constant (16 bins); the "
          "isotropy and orientation rows' matched is const")
    print(f"{'field':11s} {'set':6s} {'mode':10s} {'const':>10s} {'matched':>10s} {'varying':>10s} {'cost':>6s} "
          f"{'vs m.':>6s} {'2 thr':>6s}")
    noise = nzp.GaborNoise(frequency=F0, isotropy=0.0)
    for name, s in sets.items():
        k = min(args.varying, len(s["p3"]))
        p3, normals, dirs = s["p3"][:k], s["normals"][:k], s["dirs"][:k]
        lo, hi = p3.min(axis=0) - 0.2, p3.max(axis=0) + 0.2
        width = hi[0] - lo[0]
        h = max(width / 64, (hi - lo).prod() ** (1 / 3) / 128)
        t = lambda q: np.clip((q[:, 0] - lo[0]) / width, 0.0, 1.0)  # noqa: E731
        iso = VoxelGrid.from_function(t, lo, hi, h, reach=noise.field_reach())
        bw = VoxelGrid.from_function(lambda q: 0.5 * 4.0 ** t(q), lo, hi, h,
                                     reach=noise.field_reach(width_factor(0.5) / width_factor(1.0)))
        turning = DirectionVoxels.from_function(
            lambda q: np.c_[np.cos(0.5 * np.pi * t(q)), np.sin(0.5 * np.pi * t(q)), np.zeros(len(q))], lo, hi, h)
        cases = {"isotropy": (dirs, dict(isotropy_field=iso)), "bandwidth": (dirs, dict(bandwidth_field=bw)),
                 "orientation": (None, dict(direction_field=turning))}
        parts = matched_runs(0.5 * 4.0 ** t(p3), lambda v: nzp.GaborNoise(frequency=F0, bandwidth=v, isotropy=0.0))
        for field_name, (d, kw) in cases.items():
            for fp in (False, True):
                f3 = s["f3"][:k] if fp else None
                runs = {
                    "const": lambda: noise.surface(p3, normals, dirs, footprints=f3, threads=1),
                    ("varying", 1): lambda: noise.varying(p3, normals, d, f3, threads=1, **kw),
                    ("varying", 2): lambda: noise.varying(p3, normals, d, f3, threads=2, **kw),
                }
                if field_name == "bandwidth":
                    runs["matched"] = lambda: matched_time(parts, p3, normals, dirs, f3)
                times, _ = best_times(runs, max(1, args.repeat // 2))
                r_const, r1, r2 = k / times["const"], k / times[("varying", 1)], k / times[("varying", 2)]
                r_match = k / times.get("matched", times["const"])
                print(f"{field_name:11s} {name:6s} {'filtered' if fp else 'unfiltered':10s} {r_const / 1e6:8.3f} M "
                      f"{r_match / 1e6:8.3f} M {r1 / 1e6:8.3f} M {r_const / r1:6.1f} {r_match / r1:6.1f} "
                      f"{r2 / r1:6.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024, help="coherent grid is size x size (default 1024)")
    ap.add_argument("--random", type=int, default=200_000, help="random points (default 200000)")
    ap.add_argument("--baseline-samples", type=int, default=100_000,
                    help="samples timed for the slow baseline (default 100000)")
    ap.add_argument("--isotropy", type=float, nargs="+", default=[0.0, 1.0], help="isotropy values (default 0 1)")
    ap.add_argument("--repeat", type=int, default=5, help="runs per measurement, best kept (default 5)")
    ap.add_argument("--varying", type=int, default=4_000,
                    help="samples timed for the varying-frequency rows (default 4000)")
    run(ap.parse_args())


if __name__ == "__main__":
    main()
