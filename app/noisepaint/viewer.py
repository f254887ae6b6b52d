"""The filtered preview inside pyvista: beside an interactive 3D view, or from any Plotter.

* :func:`preview_from_plotter` — the preview of what a Plotter's camera sees (scripts, notebooks).
* :func:`attach_preview` — give a two-viewport Plotter a key (default ``p``) that renders the
  filtered preview of the left viewport's current camera and shows it in the right one.
* :func:`show` — the viewer: the mesh with the noise per vertex on the left (orbit it), the
  filtered preview of that view on the right, refreshed with ``p`` — rendered on a worker
  thread (:class:`BackgroundPreview`), so the window stays live. ``noisepaint view`` runs it.
"""
from __future__ import annotations

import numpy as np

from .noise.layers import Layers
from .previews import preview
from .raycast import Camera

__all__ = ["preview_from_plotter", "attach_preview", "BackgroundPreview", "show"]


def _renderer_camera(plotter, index: int, width: int | None = None, height: int | None = None) -> Camera:
    renderer = plotter.renderers[index]
    cam = renderer.camera
    # the viewport's pixel size: the window's times the viewport's fraction
    x0, y0, x1, y1 = renderer.GetViewport()
    w, h = plotter.window_size
    vw = max(1, int(round((x1 - x0) * w)))
    vh = max(1, int(round((y1 - y0) * h)))
    return Camera(tuple(cam.position), tuple(cam.focal_point), tuple(cam.up), float(cam.view_angle),
                  int(width or vw), int(height or vh))


def preview_from_plotter(plotter, surface, layers: Layers | None = None, *, renderer: int = 0, width=None,
                         height=None, **kwargs):
    """:func:`noisepaint.preview` through the camera of `plotter` (its renderer `renderer`, at
    that viewport's pixel size unless given)."""
    return preview(surface, layers, _renderer_camera(plotter, renderer, width, height), **kwargs)


def _image_mesh(image: np.ndarray):
    """A unit-height plane textured with `image` (rows top down)."""
    import pyvista as pv

    h, w = image.shape[:2]
    plane = pv.Plane(center=(w / h / 2, 0.5, 0), direction=(0, 0, 1), i_size=w / h, j_size=1.0)
    plane.texture_map_to_plane(inplace=True)
    rgb = (np.clip(image, 0, 1) * 255).astype(np.uint8)
    return plane, pv.Texture(np.ascontiguousarray(rgb))


def _show_image(plotter, image, target: int, source: int) -> None:
    """Put `image` into renderer `target`, filling its viewport; VTK calls, the UI thread only."""
    plane, texture = _image_mesh(image)
    plotter.subplot(0, target)
    plotter.remove_actor("noisepaint-preview", reset_camera=False, render=False)
    plotter.add_mesh(plane, texture=texture, name="noisepaint-preview", lighting=False, show_scalar_bar=False)
    # the image fills the viewport: parallel view of the unit-height plane, no margin
    h, w = image.shape[:2]
    centre = (w / h / 2, 0.5, 0.0)
    plotter.camera.parallel_projection = True
    plotter.camera.focal_point = centre
    plotter.camera.position = (centre[0], centre[1], 10.0)
    plotter.camera.up = (0.0, 1.0, 0.0)
    plotter.camera.parallel_scale = 0.5
    plotter.subplot(0, source)
    plotter.render()


def _status(plotter, text: str, target: int, source: int) -> None:
    """A line of text in renderer `target`: made once, then only its string changes (pyvista's
    add_text rebuilds the actor, a quarter second on a software-rendered display)."""
    actor = getattr(plotter, "_noisepaint_status", None)
    if actor is None:
        plotter.subplot(0, target)
        actor = plotter._noisepaint_status = plotter.add_text(text, position="lower_left", font_size=9,
                                                              name="noisepaint-status")
        plotter.subplot(0, source)
    else:
        actor.SetText(0, text)  # a corner annotation; 0 is its lower-left corner
    plotter.render()


class BackgroundPreview:
    """The viewer's key: the preview is rendered on a worker thread while the window stays live
    (orbit, zoom; VTK and the evaluator release the GIL), and shown when done.

    ``request()`` (the key) reads the camera — a VTK call, so on the UI thread — and starts a
    render, or, while one runs, keeps the newest camera for the next. ``poll()`` (a repeating
    timer of the window, every ``interval_ms``) shows a finished render and starts the kept one.
    ``busy`` says whether a render is in flight.
    """

    def __init__(self, plotter, surface, layers, *, source: int = 0, target: int = 1, interval_ms: int = 50,
                 **kwargs):
        from concurrent.futures import ThreadPoolExecutor

        self.plotter, self.surface, self.layers = plotter, surface, layers
        self.source, self.target, self.kwargs = source, target, kwargs
        self.interval_ms = interval_ms
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="noisepaint-preview")
        self._future = None
        self._queued = None
        self.last = None  # the last PreviewResult shown

    @property
    def busy(self) -> bool:
        return self._future is not None

    def request(self) -> None:
        camera = _renderer_camera(self.plotter, self.source)
        if self.busy:
            self._queued = camera
            _status(self.plotter, "rendering the preview… (the new view is next)", self.target, self.source)
            return
        self._start(camera)

    def _start(self, camera) -> None:
        self._future = self._pool.submit(preview, self.surface, self.layers, camera, **self.kwargs)
        _status(self.plotter, "rendering the preview…", self.target, self.source)

    def poll(self, *_) -> None:
        if self._future is None or not self._future.done():
            return
        future, self._future = self._future, None
        try:
            self.last = future.result()
        except Exception as exc:  # shown in the window, not lost in a terminal
            _status(self.plotter, f"preview failed: {exc}", self.target, self.source)
        else:
            _status(self.plotter, "", self.target, self.source)
            _show_image(self.plotter, self.last.image, self.target, self.source)
        if self._queued is not None:
            camera, self._queued = self._queued, None
            self._start(camera)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


def attach_preview(plotter, surface, layers: Layers | None = None, *, key: str = "p", source: int = 0,
                   target: int = 1, background: bool = True, **kwargs):
    """On `key`, render the filtered preview of renderer `source`'s camera and show it in
    renderer `target` (a Plotter made with ``shape=(1, 2)``). With ``background`` (a window
    with an event loop) the render runs off the UI thread (:class:`BackgroundPreview`, polled by
    a repeating timer); returns the callback that renders now, on this thread."""
    if len(plotter.renderers) <= max(source, target):
        raise ValueError(f"the plotter needs renderers {source} and {target}: make it with shape=(1, 2)")

    def refresh():
        result = preview_from_plotter(plotter, surface, layers, renderer=source, **kwargs)
        _show_image(plotter, result.image, target, source)
        return result

    if background:
        worker = BackgroundPreview(plotter, surface, layers, source=source, target=target, **kwargs)
        plotter.add_key_event(key, worker.request)
        plotter.iren.add_observer("TimerEvent", worker.poll)
        refresh.worker = worker
    else:
        plotter.add_key_event(key, refresh)
    return refresh


def show(surface, layers: Layers | None = None, *, window_size=(1400, 700), off_screen: bool = False,
         screenshot=None, cmap: str = "YlOrBr_r", up="auto", **kwargs):
    """Open the viewer (or, with ``off_screen``, render it once and return the Plotter; with
    ``screenshot`` a path, save the window there). ``up``: as for Camera.framing."""
    import pyvista as pv

    from . import fields
    from . import samples as S

    if layers is None:
        layers = Layers.preset("granite")
    resolved = layers.resolve(surface.diagonal).bind(surface)
    field = fields.for_layers(surface, kwargs.get("directions"), resolved, "surface")
    resolved = resolved.for_field(field)
    values = resolved.evaluate(S.vertices(surface, field=field), "surface")
    faces = np.c_[np.full(len(surface.faces), 3), surface.faces].ravel()
    poly = pv.PolyData(surface.vertices, faces)
    poly.point_data["noise"] = values
    plotter = pv.Plotter(shape=(1, 2), window_size=window_size, off_screen=off_screen,
                         title=f"noisepaint view — {surface.name}")
    plotter.subplot(0, 0)
    plotter.add_text("3D view (noise per vertex) — press p for the filtered preview", font_size=9)
    plotter.add_mesh(poly, scalars="noise", cmap=cmap, clim=(-2.5, 2.5), smooth_shading=True, show_scalar_bar=False)
    cam = Camera.framing(surface, window_size[0] // 2, window_size[1], up=up)
    plotter.camera.position, plotter.camera.focal_point = cam.position, cam.focal_point
    plotter.camera.up, plotter.camera.view_angle = cam.up, cam.fov
    plotter.renderer.camera_set = True  # keep this view: no automatic reset on the first render
    plotter.subplot(0, 1)
    plotter.add_text("filtered preview (one ray per pixel)", font_size=9)
    plotter.subplot(0, 0)
    _status(plotter, "", 1, 0)
    refresh = attach_preview(plotter, surface, layers, cmap=cmap, background=not off_screen, **kwargs)
    refresh()
    if screenshot is not None:
        from . import texio

        # through texio: written atomically and checked, as every output is
        texio.write_rgb(screenshot, plotter.screenshot(return_img=True) / 255.0)
    if off_screen:
        return plotter
    worker = refresh.worker
    plotter.iren.create_timer(worker.interval_ms, repeating=True)
    try:
        plotter.show(interactive_update=True, auto_close=False)
        _event_loop(plotter)
    finally:
        worker.close()
        plotter.close()
    return plotter


def _event_loop(plotter, idle_seconds: float = 0.01) -> None:
    """VTK's own loop (``Start``) holds the GIL while it waits for events, which starves the
    preview thread to a tenth of its speed; this loop takes the events that are there and then
    sleeps, GIL released, until the window is closed."""
    import time

    iren = plotter.iren
    while iren.interactor is not None and not iren.interactor.GetDone():
        iren.process_events()
        time.sleep(idle_seconds)

