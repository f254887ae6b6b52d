"""Batch job files: TOML or JSON, read and checked whole before any work starts.

A job file has an optional ``[defaults]`` table and one or more ``[[job]]`` tables; a key in a
job overrides the default. Each job bakes every mesh it names at every size it names; its
``outputs`` are the files written from each bake. Every problem in the file is collected, each
named by its job, line (TOML) and key, and reported together (:class:`JobFileError`).

.. code-block:: toml

    [defaults]
    size = 2048
    preset = "granite"
    outputs = ["out/{mesh}-{size}.<UDIM>.exr",
               {path = "out/{mesh}-{size}.<UDIM>.png", colormap = "viridis"},
               {path = "out/{mesh}-{size}-normal.<UDIM>.png", map = "normal"}]

    [[job]]
    mesh = ["assets/*.obj", "capsule_uv"]     # paths or globs (relative to this file), or bundled names
    size = [1024, 2048]

    [[job]]
    name = "rock"
    mesh = "assets/rock.ply"
    layers = "rock-layers.json"
    domain = "solid"
    mipmaps = true
    outputs = ["out/rock.tx"]

The full schema is :data:`KEYS` (documented in docs/batch.md).
"""
from __future__ import annotations

import difflib
import glob
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["JobFileError", "Bake", "Output", "read", "KEYS", "MAPS"]

MAPS = ("noise", "color", "normal")

# key: (what it must be, checker name); the checkers below say the same in their messages
KEYS = {
    "name": "a name for {job} in output paths",
    "mesh": "a mesh path or glob (relative to the job file), a bundled mesh name, or a list of them",
    "session": "a paint session (.noisepaint) to bake instead of layers; its own mesh unless mesh is given",
    "preset": "a named layer stack",
    "layers": "a layers file (JSON, relative to the job file)",
    "layer": "one Gabor layer: a table of frequency, bandwidth, isotropy, orientation, seed, units",
    "size": "texels per side: an integer 1..65536, or a list of them",
    "domain": "surface, solid, uv or triplanar",
    "direction": "'curvature', an axis 'x,y,z' or a list of three numbers",
    "sharpness": "triplanar blend exponent, > 0 and <= 64",
    "filtered": "true (analytic filtering) or false (point samples)",
    "filter_width": "the texel filter's standard deviation in texels, > 0",
    "padding": "'infinite' or a number of texels >= 0",
    "mipmaps": "true: bake every mip level (into .exr / .tx outputs)",
    "compensate": "uv domain: distortion compensation (true)",
    "atlas": "true: ignore the mesh's uvs and make an atlas",
    "atlas_mode": "auto, quality or fast",
    "colormap": "colour map of color outputs",
    "bits": "8 or 16 bits per channel of PNG / TIFF outputs",
    "outputs": "a list of output paths or tables {path, map, colormap, bits, float, variance_channel, strength}",
    "band_texels": "texels per work unit for large sizes (default 4194304: 2048 x 2048)",
}
OUTPUT_KEYS = ("path", "map", "colormap", "bits", "float", "variance_channel", "strength")
DEFAULTS = {"size": 2048, "domain": "surface", "sharpness": 4.0, "filtered": True, "filter_width": 0.5,
            "padding": "infinite", "mipmaps": False, "compensate": True, "atlas": False, "atlas_mode": "auto",
            "colormap": "YlOrBr_r", "bits": 8, "band_texels": 2048 * 2048}
FIELDS = ("mesh", "job", "size", "map", "layers")  # {name} fields of output paths


class JobFileError(ValueError):
    """A job file that cannot be run: ``errors`` lists every problem, one line each."""

    def __init__(self, path, errors: list[str]):
        self.errors = list(errors)
        n = len(self.errors)
        super().__init__(f"{path}: {n} error{'s' if n > 1 else ''}, nothing was done:\n  " + "\n  ".join(self.errors))


@dataclass(frozen=True)
class Output:
    """One file per UDIM tile of a bake (``<UDIM>`` in the path, or .NNNN before the extension
    when the mesh's uvs span several tiles)."""

    path: Path
    map: str = "noise"
    colormap: str = "YlOrBr_r"
    bits: int = 8
    float: bool = False
    variance_channel: bool = False
    strength: float = 0.5

    def options(self) -> dict:
        return {"path": str(self.path), "map": self.map, "colormap": self.colormap, "bits": self.bits,
                "float": self.float, "variance_channel": self.variance_channel, "strength": self.strength}


@dataclass(frozen=True)
class Bake:
    """One bake of the batch: a mesh at a size with a layer source and options, and the files
    written from it."""

    where: str                  # "job 2 (line 14)": for messages
    mesh: Path | None           # None: the session's own mesh
    source: tuple               # ("preset", name) | ("layers", path) | ("layer", dict) | ("session", path)
    size: int
    options: dict               # bake options: domain, direction, sharpness, filtered, ...
    outputs: tuple[Output, ...] = field(default_factory=tuple)

    @property
    def variance(self) -> bool:
        """Whether the bake keeps the surviving variance (colour maps and variance channels read it)."""
        return any(o.map == "color" or o.variance_channel for o in self.outputs)

    @property
    def mesh_key(self) -> tuple:
        """Bakes with one key share a mesh, its atlas and its texels."""
        return (str(self.mesh), bool(self.options["atlas"]), self.options["atlas_mode"])


# --- reading --------------------------------------------------------------------------------

def read(path) -> list[Bake]:
    """The bakes of job file `path` (.toml or .json), every key checked, every mesh glob and
    file named found; raises :class:`JobFileError` listing every problem, or FileNotFoundError."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"job file {path} does not exist" if not path.exists() else
                                f"job file {path} is not a file")
    text = path.read_text(encoding="utf-8", errors="replace")
    suffix = path.suffix.lower()
    if suffix == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise JobFileError(path, [f"not valid TOML: {exc}"]) from None
        lines = _toml_lines(text)
    elif suffix == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise JobFileError(path, [f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})"]) from None
        lines = None
    else:
        raise ValueError(f"job file {path}: must end in .toml or .json")
    checker = _Checker(path, lines)
    bakes = checker.bakes(data)
    if checker.errors:
        raise JobFileError(path, checker.errors)
    return bakes


def _toml_lines(text: str) -> dict:
    """Where TOML keys sit: {(job index or None for defaults, key): line}, found by scanning the
    text (tomllib gives values only)."""
    out, section = {}, "top"
    jobs = -1
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if re.match(r"^\[\[\s*job\s*\]\]", stripped):
            jobs += 1
            section = jobs
            out.setdefault((section, None), number)
        elif re.match(r"^\[\s*defaults\s*\]", stripped):
            section = "defaults"
            out.setdefault((section, None), number)
        elif stripped.startswith("["):
            section = stripped
        else:
            m = re.match(r"^([A-Za-z_][A-Za-z0-9_-]*)\s*=", stripped)
            if m:
                out.setdefault((section, m.group(1)), number)
    return out


class _Checker:
    def __init__(self, path: Path, lines: dict | None):
        self.path, self.lines = path, lines
        self.folder = path.parent
        self.errors: list[str] = []

    # where a problem is: "job 2 (line 14): size" ------------------------------------------
    def _where(self, section, key=None) -> str:
        name = "defaults" if section == "defaults" else f"job {section + 1}" if isinstance(section, int) else "file"
        line = None
        if self.lines is not None:
            base = key.split("[")[0] if key else None  # outputs[2] sits on the line of outputs
            line = self.lines.get((section, base)) or self.lines.get((section, None))
        at = f"{name} (line {line})" if line else name
        return f"{at}: {key}" if key else at

    def error(self, section, key, text):
        message = f"{self._where(section, key)}: {text}"
        if message not in self.errors:  # a default's problem is found once per job that uses it
            self.errors.append(message)

    # the whole file ------------------------------------------------------------------------
    def bakes(self, data) -> list[Bake]:
        if not isinstance(data, dict):
            self.errors.append("the file must hold a table (TOML) or an object (JSON) with 'job' entries")
            return []
        for key in data:
            if key not in ("defaults", "job"):
                self.error("file", key, "unknown key; a job file has 'defaults' and 'job'")
        defaults = data.get("defaults", {})
        if not isinstance(defaults, dict):
            self.error("file", "defaults", "must be a table")
            defaults = {}
        jobs = data.get("job")
        if jobs is None:
            self.errors.append("no [[job]] entries (JSON: a 'job' list): nothing to bake")
            return []
        if not isinstance(jobs, list) or not all(isinstance(j, dict) for j in jobs):
            self.error("file", "job", "must be a list of tables ([[job]] in TOML)")
            return []
        self._keys("defaults", defaults, allow_mesh=True)
        bakes: list[Bake] = []
        for k, job in enumerate(jobs):
            self._keys(k, job, allow_mesh=True)
            bakes += self._job(k, {**DEFAULTS, **defaults, **job}, defaults, job)
        self._unique_outputs(bakes)
        return bakes

    def _keys(self, section, table, allow_mesh):
        for key in table:
            if key not in KEYS:
                close = difflib.get_close_matches(str(key).replace("-", "_"), KEYS, n=1, cutoff=0.75)
                hint = f" (did you mean {close[0]!r}?)" if close else f"; keys: {', '.join(KEYS)}"
                self.error(section, key, f"unknown key{hint}")

    def _origin(self, k, key, job):
        """The section a merged key came from: the job's own, else the defaults."""
        return k if key in job else "defaults"

    # one job -------------------------------------------------------------------------------
    def _job(self, k, merged, defaults, job) -> list[Bake]:
        at = lambda key: self._origin(k, key, job)  # noqa: E731
        before = len(self.errors)
        source = self._source(k, merged, job)
        meshes = self._meshes(k, merged, job, session=source is not None and source[0] == "session")
        sizes = self._sizes(at("size"), merged["size"])
        options = self._options(at, merged)
        outputs = self._outputs(at("outputs"), merged.get("outputs"), merged)
        name = merged.get("name", f"job{k + 1}")
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.+-]+", name or ""):
            self.error(at("name"), "name", f"must be letters, digits, '_', '.', '+' or '-', got {name!r}")
        if len(self.errors) > before or source is None:
            return []
        layers_name = {"preset": lambda v: v, "layers": lambda v: Path(v).stem, "layer": lambda v: "layer",
                       "session": lambda v: Path(v).stem}[source[0]](source[1])
        bakes = []
        for mesh in meshes:
            for size in sizes:
                fields_ = {"mesh": mesh.stem if mesh is not None else Path(source[1]).stem, "job": name,
                           "size": size, "layers": layers_name}
                files = tuple(Output(self.folder / o["path"].format(**fields_, map=o["map"]),
                                     **{key: v for key, v in o.items() if key != "path"}) for o in outputs)
                bakes.append(Bake(self._where(k), mesh, source, size, options, files))
        return bakes

    def _source(self, k, merged, job):
        # a job's own layer source replaces the defaults' one
        own = [key for key in ("preset", "layers", "layer", "session") if key in job]
        given = own or [key for key in ("preset", "layers", "layer", "session") if key in merged]
        if len(given) > 1:
            self.error(k if own else "defaults", given[1], f"give one of preset, layers, layer and session, "
                       f"not {' and '.join(given)}")
            return None
        kind = given[0] if given else "preset"
        value = merged.get(kind, "granite")
        where = k if kind in job else "defaults"
        from ..noise.layers import PRESETS, Layers

        if kind == "preset":
            if value not in PRESETS:
                self.error(where, kind, f"unknown preset {value!r}; presets: {', '.join(sorted(PRESETS))}")
                return None
            return ("preset", value)
        if kind == "layer":
            if not isinstance(value, dict):
                self.error(where, kind, "must be a table of frequency, bandwidth, isotropy, orientation, seed, units")
                return None
            try:
                Layers.single(**value)
            except (TypeError, ValueError) as exc:
                self.error(where, kind, str(exc))
                return None
            return ("layer", dict(value))
        if not isinstance(value, str):
            self.error(where, kind, f"must be a file name, got {value!r}")
            return None
        file = self.folder / value
        if not file.is_file():
            self.error(where, kind, f"{file} does not exist")
            return None
        if kind == "layers":
            try:
                Layers.load(file)
            except (ValueError, OSError) as exc:
                self.error(where, kind, str(exc))
                return None
        else:
            from ..paint import session as sessions

            try:
                sessions.load(file)
            except (ValueError, OSError) as exc:
                self.error(where, kind, str(exc))
                return None
        return (kind, file)

    def _meshes(self, k, merged, job, session: bool) -> list:
        where = self._origin(k, "mesh", job)
        spec = merged.get("mesh")
        if spec is None:
            if session:
                return [None]
            self.error(k, "mesh", "missing: every job names its meshes (paths, globs or bundled names)")
            return []
        items = spec if isinstance(spec, list) else [spec]
        if not items or not all(isinstance(s, str) and s for s in items):
            self.error(where, "mesh", "must be a path, a glob or a bundled mesh name, or a list of them")
            return []
        from .. import data
        from ..meshio import SUPPORTED_SUFFIXES

        found: list[Path] = []
        for item in items:
            p = Path(item)
            if not p.suffix and not any(ch in item for ch in "*?["):
                try:
                    found.append(data.bundled_mesh(item))
                except ValueError as exc:
                    self.error(where, "mesh", f"{item}: not a file here and {exc}")
                continue
            base = p if p.is_absolute() else self.folder / p
            matches = sorted(Path(m) for m in glob.glob(str(base), recursive=True))
            if not matches:
                self.error(where, "mesh", f"{item}: {'no file matches it' if any(c in item for c in '*?[') else 'no such file'}"
                           f" (looked for {base})")
            for m in matches:
                if m.suffix.lower() not in SUPPORTED_SUFFIXES:
                    self.error(where, "mesh", f"{m}: not a mesh file (supported: {', '.join(SUPPORTED_SUFFIXES)})")
                elif m.is_file():
                    found.append(m)
        unique, seen = [], set()
        for m in found:
            if m.resolve() not in seen:
                seen.add(m.resolve())
                unique.append(m)
        return unique

    def _sizes(self, where, value) -> list[int]:
        items = value if isinstance(value, list) else [value]
        ok = bool(items) and all(isinstance(s, int) and not isinstance(s, bool) and 1 <= s <= 65536 for s in items)
        if not ok:
            self.error(where, "size", f"must be an integer from 1 to 65536 or a list of them, got {value!r}")
            return []
        return sorted(set(items))

    def _options(self, at, merged) -> dict:
        from ..noise.layers import DOMAINS

        def check(key, ok, must):
            if not ok:
                self.error(at(key), key, f"must be {must}, got {merged[key]!r}")

        def boolean(key):
            check(key, isinstance(merged[key], bool), "true or false")

        def number(key, lo, hi):
            v = merged[key]
            check(key, isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and lo < v <= hi,
                  f"a number above {lo:g} and at most {hi:g}")

        check("domain", merged["domain"] in DOMAINS, f"one of {', '.join(DOMAINS)}")
        check("atlas_mode", merged["atlas_mode"] in ("auto", "quality", "fast"), "auto, quality or fast")
        for key in ("filtered", "mipmaps", "compensate", "atlas"):
            boolean(key)
        number("sharpness", 0.0, 64.0)
        number("filter_width", 0.0, 64.0)
        padding = merged["padding"]
        check("padding", padding == "infinite" or (isinstance(padding, int) and not isinstance(padding, bool)
                                                   and 0 <= padding <= 65536), "'infinite' or texels 0..65536")
        band = merged["band_texels"]
        check("band_texels", isinstance(band, int) and not isinstance(band, bool) and 4096 <= band <= 1 << 30,
              "an integer from 4096 to 2^30")
        direction = merged.get("direction")
        if direction is not None:
            ok = direction == "curvature"
            if isinstance(direction, str) and not ok:
                try:
                    direction = [float(x) for x in direction.split(",")]
                except ValueError:
                    direction = None
            if isinstance(direction, list):
                ok = len(direction) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                 and math.isfinite(x) for x in direction) and any(direction)
                direction = tuple(float(x) for x in direction) if ok else None
            if not ok:
                self.error(at("direction"), "direction",
                           f"must be 'curvature', an axis 'x,y,z' or [x, y, z] (not all 0), got {merged['direction']!r}")
        return {"domain": merged["domain"], "direction": direction, "sharpness": float(merged["sharpness"]),
                "filtered": merged["filtered"], "filter_width": float(merged["filter_width"]), "padding": padding,
                "mipmaps": merged["mipmaps"], "compensate": merged["compensate"], "atlas": merged["atlas"],
                "atlas_mode": merged["atlas_mode"], "band_texels": band}

    def _outputs(self, where, value, merged) -> list[dict]:
        from .. import colormaps, texio

        if value is None:
            self.error(where, "outputs", "missing: list the files to write (e.g. [\"out/{mesh}.exr\"])")
            return []
        if not isinstance(value, list) or not value:
            self.error(where, "outputs", "must be a non-empty list of paths or tables")
            return []
        out = []
        for n, item in enumerate(value, 1):
            o = {"path": item} if isinstance(item, str) else item
            label = f"outputs[{n}]"
            if not isinstance(o, dict) or not isinstance(o.get("path"), str) or not o["path"]:
                self.error(where, label, "must be a path or a table with a 'path'")
                continue
            bad = [key for key in o if key not in OUTPUT_KEYS]
            if bad:
                self.error(where, label, f"unknown key {bad[0]!r}; an output has {', '.join(OUTPUT_KEYS)}")
                continue
            suffix = Path(o["path"].replace("<UDIM>", "1001")).suffix.lower()
            kind = o.get("map", "noise" if suffix in texio.DATA_EXTS else "color")
            if kind not in MAPS:
                self.error(where, label, f"map must be one of {', '.join(MAPS)}, got {kind!r}")
                continue
            allowed = texio.DATA_EXTS if kind == "noise" else texio.COLOR_EXTS
            if suffix not in allowed:
                self.error(where, label, f"{o['path']}: a {kind} map is written as {', '.join(allowed)}")
                continue
            if suffix == ".tx" and not merged["mipmaps"]:
                self.error(where, label, f"{o['path']}: a .tx texture is mip-mapped: set mipmaps = true")
                continue
            try:
                o["path"].format(**{f: f for f in FIELDS})
            except (KeyError, IndexError, ValueError) as exc:
                self.error(where, label, f"{o['path']}: unknown field {exc}; paths may use "
                           + ", ".join("{" + f + "}" for f in FIELDS) + " and <UDIM>")
                continue
            colormap = o.get("colormap", merged["colormap"])
            bits = o.get("bits", merged["bits"])
            strength = o.get("strength", 0.5)
            if kind == "color":
                try:
                    colormaps.apply([0.0], cmap=colormap)
                except (ValueError, TypeError) as exc:
                    self.error(where, label, f"colormap: {exc}")
                    continue
            if bits not in (8, 16) or isinstance(bits, bool):
                self.error(where, label, f"bits must be 8 or 16, got {bits!r}")
                continue
            flags = {key: o.get(key, False) for key in ("float", "variance_channel")}
            if not all(isinstance(v, bool) for v in flags.values()):
                self.error(where, label, "float and variance_channel must be true or false")
                continue
            if not (isinstance(strength, (int, float)) and not isinstance(strength, bool) and 0 < strength <= 100):
                self.error(where, label, f"strength must be a number above 0 and at most 100, got {strength!r}")
                continue
            out.append({"path": o["path"], "map": kind, "colormap": colormap, "bits": bits, **flags,
                        "strength": float(strength)})
        return out

    def _unique_outputs(self, bakes: list[Bake]) -> None:
        seen: dict[Path, str] = {}
        for b in bakes:
            for o in b.outputs:
                key = Path(str(o.path.resolve()).replace("<UDIM>", "1001"))
                if key in seen and not self.errors:
                    self.errors.append(f"{b.where}: outputs: {o.path} is written by {seen[key]} too; put {{mesh}}, "
                                       "{size} or {job} in the path")
                seen.setdefault(key, f"{b.where}" + (f" ({b.mesh.name} at {b.size})" if b.mesh else ""))
