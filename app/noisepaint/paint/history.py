"""Undo and redo per stroke, as sparse diffs in bounded memory.

A stroke changes some texels of some painted images (a layer's mask, its frequency scale) or
the comb strokes that define a layer's direction field. Its :class:`Change` keeps, per image touched,
the flat indices of the texels it changed with their values before and after — nothing else —
so a step costs what the stroke painted, not the image. :class:`History` keeps at least
`min_steps` of them and drops the oldest beyond `max_bytes`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import sets

__all__ = ["Change", "History"]


@dataclass
class Change:
    """One undoable step: ``images`` maps (layer, field name) to (indices, before, after); a comb
    step also holds its layer's comb strokes before and after it; ``label`` says what it was."""

    label: str
    images: dict = field(default_factory=dict)
    combs: tuple | None = None  # (layer uid, its strokes before, its strokes after)
    created: dict = field(default_factory=dict)  # key -> the fill of an image the step created

    @property
    def nbytes(self) -> int:
        size = sum(i.nbytes + b.nbytes + a.nbytes for i, b, a in self.images.values())
        if self.combs:
            size += sum(np.asarray(s).nbytes for strokes in self.combs[1:] for s in strokes)
        return size + 200

    def empty(self) -> bool:
        return not self.images and not self.combs and not self.created


class Recorder:
    """Collects a stroke's change as it paints: the first value each texel had, the last it got."""

    def __init__(self, label: str):
        self.label = label
        self._before: dict = {}  # key -> (index arrays, value arrays, touched flags), grown per dab
        self.created: dict = {}  # key -> fill, for images this stroke created

    def create(self, key, fill: float) -> None:
        """Note that the stroke created image `key` filled with `fill` (undo removes it)."""
        self.created.setdefault(key, float(fill))

    def touch(self, key, image: np.ndarray, indices: np.ndarray) -> None:
        """Call before image[indices] changes: remembers the values of texels not yet touched."""
        held = self._before.get(key)
        if held is None:
            held = self._before[key] = ([], [], np.zeros(image.size, bool))
        idx, before, seen = held
        fresh = sets.unique(indices[~seen[indices]]).astype(np.int64)
        if len(fresh):
            seen[fresh] = True
            idx.append(fresh)
            before.append(image.reshape(-1)[fresh].copy())

    def finish(self, images: dict, combs=None) -> Change:
        """The change, reading each touched texel's value now from `images` (key -> image)."""
        out = {}
        for key, (idx, before, _) in self._before.items():
            i = np.concatenate(idx)
            b = np.concatenate(before)
            a = images[key].reshape(-1)[i].copy()
            moved = a != b
            if moved.any():
                out[key] = (i[moved].astype(np.int32), b[moved], a[moved])
        return Change(self.label, out, combs, dict(self.created))


class History:
    """Undo and redo stacks of :class:`Change`: at least `min_steps` kept, the oldest dropped
    beyond that when the steps hold more than `max_bytes`."""

    def __init__(self, min_steps: int = 50, max_bytes: int = 512 << 20):
        self.min_steps, self.max_bytes = int(min_steps), int(max_bytes)
        self.undo_steps: list[Change] = []
        self.redo_steps: list[Change] = []

    def push(self, change: Change) -> None:
        if change.empty():
            return
        self.undo_steps.append(change)
        self.redo_steps.clear()
        while len(self.undo_steps) > self.min_steps and self.nbytes > self.max_bytes:
            self.undo_steps.pop(0)

    @property
    def nbytes(self) -> int:
        return sum(c.nbytes for c in self.undo_steps) + sum(c.nbytes for c in self.redo_steps)

    def undo(self) -> Change | None:
        """The step to revert (moved to the redo stack), or None."""
        if not self.undo_steps:
            return None
        change = self.undo_steps.pop()
        self.redo_steps.append(change)
        return change

    def redo(self) -> Change | None:
        if not self.redo_steps:
            return None
        change = self.redo_steps.pop()
        self.undo_steps.append(change)
        return change
