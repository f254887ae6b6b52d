"""Named layer stacks, as plain data: importing them costs nothing (the command line lists them).

Frequencies are in cycles per bounding-box diagonal of the mesh, so a preset looks the same on a
mesh of any size. :meth:`noisepaint.Layers.preset` makes one a :class:`~noisepaint.Layers`.
"""
import math

# name: (description, layers: keyword arguments of noisepaint.Layer)
PRESETS = {
    "granite": ("isotropic, three octaves: speckled stone",
                ({"frequency": 20.0, "isotropy": 1.0, "seed": 11, "weight": 1.0},
                 {"frequency": 40.0, "isotropy": 1.0, "seed": 12, "weight": 0.6},
                 {"frequency": 80.0, "isotropy": 1.0, "seed": 13, "weight": 0.35})),
    "sand": ("isotropic and narrow-band: a ring in the spectrum, ripples of one size",
             ({"frequency": 60.0, "bandwidth": 0.35, "isotropy": 1.0, "seed": 21},)),
    "brushed": ("fine stripes along the direction field with a faint isotropic undertone",
                ({"frequency": 90.0, "bandwidth": 0.6, "orientation": math.pi / 2, "isotropy": 0.02, "seed": 31},
                 {"frequency": 15.0, "isotropy": 1.0, "seed": 32, "weight": 0.3})),
    "straw": ("stripes running along the direction field, a little spread",
              ({"frequency": 40.0, "orientation": math.pi / 2, "isotropy": 0.08, "seed": 41},)),
    "woven": ("two stripe layers at right angles",
              ({"frequency": 35.0, "bandwidth": 0.6, "orientation": 0.0, "isotropy": 0.0, "seed": 51},
               {"frequency": 35.0, "bandwidth": 0.6, "orientation": math.pi / 2, "isotropy": 0.0, "seed": 52})),
}
