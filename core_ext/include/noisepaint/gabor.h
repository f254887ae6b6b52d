// noisepaint/gabor.h — sparse Gabor convolution noise with exact analytic filtering.
//
// Offers, for one sample at a time (callers parallelise over samples):
//   Model(Params)                    derived constants: kernel width a, support radius R,
//                                    cell sizes, impulse densities, analytic variances
//   eval_uv(model, uv, J, F, ...)    2D noise in texture space; J (2x2, uv -> tangent frame)
//                                    pre-distorts the kernel, F (2x2, d uv / d pixel) filters
//   eval_solid(model, x, F, ...)     3D noise; F (3x2, d x / d pixel) filters
//   eval_surface(model, x, n, d, F, ...)
//                                    2D kernels in the tangent plane at x from a 3D impulse
//                                    process; d is the direction field (or null: isotropic)
//   run_uv, run_solid, run_surface   runs of samples: the same values as eval_* one by one, faster
// Every result is normalised by the analytic variance of the unfiltered noise (window
// included): zero mean, unit variance; values lie within about +-5 in practice. `var`, when
// not null, receives the fraction of that variance the filter lets through (1 unfiltered).
// A non-finite input gives NaN; a zero or non-finite footprint gives the unfiltered kernel.
//
// The headers, in the order a reader follows a sample:
//   gabor/kernel.h       the kernel, its parameters and derived constants (Params, Model)
//   gabor/impulses.h     the impulse process: generation, the cell cache, gathering
//   gabor/surviving.h    the variance a filter lets through
//   gabor/filter.h       exact filtering, the readable reference set-up (prepare_reference)
//   gabor/fast_setups.h  the same set-ups fast: on named scalars and in vector lanes
//   gabor/sums.h         the sums over the impulses near a sample
//   gabor/staging.h      a worker's state, the set-up memo, a sample in two steps
//   gabor/domains.h      uv, solid and surface samples, one by one and in runs
// gabor/reference.h evaluates a sample the plain way, in double, to check them all;
// gabor/varying.h, in the same way, noise whose frequency varies over space (taken at each impulse);
// gabor/varying_fast.h the same fast, gabor/sample_order.h the order its samples are visited in.
// ------------------------------------------------------------------------------------------
#pragma once

#include "gabor/domains.h"
#include "gabor/varying.h"
