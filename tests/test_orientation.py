"""Orientation fields: the noise's spectral lobe follows a direction field that turns.

A field turning 90 degrees across the tilted plane (theta from 0 to pi/2 along it): on patches of
ten periods, the principal axis of the power spectrum (sign-free second moments of a Hann-
windowed periodogram), averaged over three seeds, within 5 degrees of the field's angle there —
with the field taken at the samples (the fast path) and where each impulse lies (a layer with a
frequency field follows its stack's direction field so).
"""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint.data import bundled_mesh

F0 = 6.0


def lobe_angle(img):
    n = img.shape[0]
    w = np.hanning(n)
    power = np.abs(np.fft.fft2((img - img.mean()) * np.outer(w, w))) ** 2
    f = np.fft.fftfreq(n)
    fy, fx = np.meshgrid(f, f, indexing="ij")  # rows: the second patch axis
    ixx, iyy, ixy = (power * fx * fx).sum(), (power * fy * fy).sum(), (power * fx * fy).sum()
    return 0.5 * np.arctan2(2 * ixy, ixx - iyy)


@pytest.mark.parametrize("where", ["samples", "impulses"])
def test_the_spectral_lobe_follows_a_turning_field(where):
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    normal = plane.vertex_normals.mean(axis=0)
    normal /= np.linalg.norm(normal)
    e1 = np.cross(normal, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    centre = plane.vertices.mean(axis=0)
    half = 0.5 * np.ptp((plane.vertices - centre) @ e1)

    def angle_at(x):
        return 0.5 * np.pi * (x + half) / (2 * half)

    theta = angle_at((plane.vertices - centre) @ e1)
    field = nzp.fields.DirectionField(plane, np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2, comb=False)
    n, size = 48, 10 / F0
    u = (np.arange(n) - n / 2 + 0.5) * size / n
    for x in (-0.75 * half, -0.4 * half, 0.0, 0.4 * half, 0.75 * half):
        grid = centre + x * e1 + u[None, :, None] * e1 + u[:, None, None] * e2
        s = nzp.samples.closest_points(plane, grid.reshape(-1, 3), field)
        angles = []
        for k in range(3):
            layers = nzp.Layers.single(frequency=F0, seed=k)
            if where == "impulses":  # a frequency field of ones: the kernels take the field where they lie
                ones = nzp.paramfields.constant(plane, 1.0, "frequency")
                layers = layers.with_field(0, "frequency", ones).for_field(field).bind(plane)
            angles.append(lobe_angle(layers.evaluate(s, "surface", filtered=False).reshape(n, n)))
        mean = np.angle(np.mean(np.exp(2j * np.array(angles)))) / 2  # lines: averaged in double angles
        error = np.degrees(np.angle(np.exp(2j * (mean - angle_at(x)))) / 2)
        assert abs(error) < 5.0, (x, np.degrees(angles), np.degrees(angle_at(x)))
