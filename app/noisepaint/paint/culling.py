"""The views' back-face culling, decided before each render from its camera.

Software OpenGL spends the paint view's render setting up triangles; culling the faces turned away
halves them (the bunny 27 → 15 ms). `backfaces.BackFaces` says from which cameras that changes
nothing in the picture; this turns it on for those and off elsewhere (looking into a hole).
"""
from __future__ import annotations

import numpy as np

# VTK fits the near plane to the visible bounds, but keeps it at least a small fraction of the
# far plane's distance (0.001-0.01); taking the larger keeps the decision right whichever it uses
_NEAR_FRACTION = 0.01


def decide(renderer, backs) -> bool:
    """Whether no back face of the surface `backs` (a BackFaces) describes can show from the
    renderer's camera as it is now, at the renderer's pixels."""
    from ..raycast import Camera

    cam = renderer.GetActiveCamera()
    w, h = renderer.GetSize()
    if cam.GetUseHorizontalViewAngle() or w < 1 or h < 1:
        return False
    view = Camera(cam.GetPosition(), cam.GetFocalPoint(), cam.GetViewUp(), cam.GetViewAngle(), w, h)
    farthest = np.linalg.norm(np.array(view.position) - 0.5 * (backs.lo + backs.hi)) + 0.5 * backs.diagonal
    near = max(cam.GetClippingRange()[0], _NEAR_FRACTION * farthest)
    return backs.hidden(view, near, parallel=bool(cam.GetParallelProjection()))


def cull_when_hidden(renderer, actor, backs) -> int:
    """Before each render of `renderer`, cull `actor`'s back faces when none can show (`decide`);
    returns the observer's tag."""
    prop = actor.GetProperty()

    def before_render(*_):
        try:
            hidden = decide(renderer, backs)
        except ValueError:  # a camera a ray caster refuses (its view-up along its direction): draw all
            hidden = False
        prop.SetBackfaceCulling(hidden)

    before_render()
    return renderer.AddObserver("StartEvent", before_render)
