"""Painting noise on a mesh: the paint window and what it stands on.

* :mod:`.brush` — which faces and texels a dab reaches (connected, front-facing, within radius)
* :mod:`.canvas` — the painted state: the atlas's texels, each layer's noise there, the painted
  fields per texel, the texture; a dab re-evaluates only the texels it touches
* :mod:`.history` — undo and redo per stroke, as sparse diffs in bounded memory
* :mod:`.session` — session files (a zip of a JSON manifest and .npz arrays), autosaves
* :mod:`.window` — the Qt window (PySide6 and pyvistaqt; imported only by ``noisepaint paint``)
"""
