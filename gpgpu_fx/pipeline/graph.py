"""The pipeline graph: input, effect and output declarations, validation, TOML files.

A pipeline is *what* to compute (Halide's algorithm); :mod:`.schedule` decides *how*
(which nodes, in what order, which buffers live when). Effects join through
:mod:`gpgpu_fx.registry`, so a new effect needs no code here.

TOML layout (see ``samples/pipelines/``)::

    [inputs.position]                  # an input node: channels read from an input file
    channels = "ViewLayer.Position"    # channel selector, as gpgpu_fx.io.read_image takes
    part = "ViewLayer.Position"        # optional part name or index
    file = 0                           # optional: which of the IN files (default 0)
    dtype = "float32"                  # optional: convert on read (half data to float32)

    [nodes.ao]                         # an effect node
    effect = "ssao"
    inputs = { position = "position", normal = "normal" }   # effect input -> source
    params = { samples = 16, radius = 1.0 }

    [[outputs]]                        # what to write; outputs sharing a file are stacked
    source = "ao"                      # a node or input name, or "node.output"
    channels = "AO"                    # channel names to write (default: carried names)
    file = "{dir}/{stem}_ao{ext}"      # optional; default "{out}", the -o path
    dtype = "half"                     # optional: half or float32 in the file

    [write]                            # optional, for every output file (the CLI's -d, --compression)
    dtype = "half"
    compression = "dwaa"

Outputs keep the pixel type of what they come from (half inputs give half files) and
the data window, display window, view and metadata of the input they descend from
through first inputs (``ssao``'s position, ``composite_ao``'s colour).
"""

from __future__ import annotations

import copy
import string
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

from .. import registry
from ..errors import ChannelError, UsageError

OUTPUT_DTYPES = ("half", "float32", "uint8", "uint16")
MAX_PIPELINE_BYTES = 1 << 20  # a pipeline file is a page of TOML; this refuses /dev/zero and typos


@dataclass
class InputDecl:
    """An input node: channels of one input file (``file`` indexes the IN list)."""

    name: str
    channels: str | list[str] | None = None
    part: str | int | None = None
    file: int = 0
    dtype: str | None = None


@dataclass
class NodeDecl:
    """An effect node: ``inputs`` maps the effect's image parameters to sources."""

    name: str
    effect: str
    inputs: dict[str, str] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class OutputDecl:
    """One requested result; ``file`` is a path template ({out}, {dir}, {stem}, {ext})."""

    source: str
    channels: str | list[str] | None = None
    file: str = "{out}"
    dtype: str | None = None
    name: str | None = None

    @property
    def key(self) -> str:
        return self.name or self.source

    def channel_list(self) -> list[str] | None:
        if self.channels is None:
            return None
        if isinstance(self.channels, str):
            return [c.strip() for c in self.channels.split(",") if c.strip()]
        return list(self.channels)


def split_ref(ref: str) -> tuple[str, str | None]:
    """``"node.output"`` -> ("node", "output"); ``"node"`` -> ("node", None)."""
    if "." in ref:
        a, b = ref.rsplit(".", 1)
        return a, b
    return ref, None


def parse_value(text: str) -> Any:
    """A ``--set`` value: a TOML value (``8``, ``1.5``, ``true``, ``[4, 4]``, ``"x"``),
    else the bare string (``rec709``)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


class Pipeline:
    """A graph of effect nodes with named inputs, parameters and outputs.

    Build it in Python::

        p = Pipeline()
        p.input("beauty", channels="R,G,B,A")
        p.node("aa", "mlaa", image="beauty", threshold=8)
        p.output("aa")
        result = p.run({"beauty": array})          # {"aa": array}

    or load it with :meth:`from_toml` (layout in the module docs). Call :meth:`validate`
    (done by :meth:`plan` and every run) for one-line errors on unknown effects and
    parameters, wrong types, missing inputs and cycles; :meth:`check_files` for channels
    that are not in an input file.
    """

    def __init__(self, name: str = "pipeline"):
        self.name = name
        self.inputs: dict[str, InputDecl] = {}
        self.nodes: dict[str, NodeDecl] = {}
        self.outputs: list[OutputDecl] = []
        self.write: dict[str, Any] = {}  # dtype, compression for every output file
        self._plans: dict = {}

    # -- building ---------------------------------------------------------------------
    def _new_name(self, name: str) -> None:
        if not name or not isinstance(name, str) or "." in name:
            raise UsageError(f"{self.name}: bad node name {name!r} (non-empty, no '.')")
        if name in self.inputs or name in self.nodes:
            raise UsageError(f"{self.name}: two nodes named {name!r}")
        self._plans.clear()

    def input(self, name: str, channels: str | Sequence[str] | None = None,
              part: str | int | None = None, file: int = 0, dtype: str | None = None) -> "Pipeline":
        """Declare an input node reading ``channels`` (of ``part``) of input file ``file``."""
        self._new_name(name)
        if not isinstance(file, int) or isinstance(file, bool) or file < 0:
            raise UsageError(f"{self.name}: input {name!r}: file must be an index >= 0, got {file!r}")
        if not (channels is None or isinstance(channels, str) or (
                isinstance(channels, (list, tuple)) and all(isinstance(c, str) for c in channels))):
            raise UsageError(f"{self.name}: input {name!r}: channels must be a string such as "
                             f"\"R,G,B\" or a list of names, got {channels!r}")
        self.inputs[name] = InputDecl(name, channels if channels is None or isinstance(channels, str)
                                      else list(channels), part, file, dtype)
        return self

    def node(self, name: str, effect: str, inputs: dict[str, str] | None = None,
             params: dict[str, Any] | None = None, **kw: Any) -> "Pipeline":
        """Declare an effect node. Keyword arguments naming one of the effect's image
        inputs connect it (``image="beauty"``); the others are parameters."""
        self._new_name(name)
        inputs = dict(inputs or {})
        params = dict(params or {})
        spec = registry.get(effect)
        for k, v in kw.items():
            (inputs if k in spec.image_params else params)[k] = v
        self.nodes[name] = NodeDecl(name, effect, inputs, params)
        return self

    def output(self, source: str, channels: str | Sequence[str] | None = None,
               file: str = "{out}", dtype: str | None = None, name: str | None = None) -> "Pipeline":
        """Request ``source`` (a node, ``node.output`` or an input) as a result."""
        self.outputs.append(OutputDecl(source, channels, file, dtype, name))
        self._plans.clear()
        return self

    def set_write(self, dtype: str | None = None, compression: str | None = None) -> "Pipeline":
        """Pixel type (``half``, ``float``, ``uint8``, ``uint16``) and compression (as
        oiiotool's) of every output file; None keeps each output's own."""
        from ..io import EXR_COMPRESSIONS, pixel_type

        if dtype is not None:
            if not isinstance(dtype, str):
                raise UsageError(f"{self.name}: write dtype must be a name such as half, got {dtype!r}")
            self.write["dtype"] = pixel_type(dtype)
        if compression is not None:
            if not isinstance(compression, str) or compression.split(":")[0] not in EXR_COMPRESSIONS + ("lzw", "zip", "jpeg", "packbits"):
                raise UsageError(f"{self.name}: unknown compression {compression!r}; EXR takes "
                                 f"{', '.join(EXR_COMPRESSIONS)}")
            self.write["compression"] = compression
        return self

    def set(self, assignment: str) -> "Pipeline":
        """Apply ``node.param=value`` (the CLI's ``--set``); the value is parsed as TOML."""
        target, sep, text = assignment.partition("=")
        node, dot, param = target.strip().partition(".")
        if not sep or not dot or not param:
            raise UsageError(f"--set needs NODE.PARAM=VALUE, got {assignment!r}")
        value = parse_value(text.strip())
        if node in self.nodes:
            spec = registry.get(self.nodes[node].effect)
            self.nodes[node].params[param] = spec.check_param(param, value, f"--set {node}")
        elif node in self.inputs:
            decl = self.inputs[node]
            if param not in ("channels", "part", "file", "dtype"):
                raise UsageError(f"--set {node}: an input takes channels, part, file or dtype, not {param!r}")
            setattr(decl, param, value)
        else:
            raise UsageError(f"--set: no node {node!r}; nodes: {', '.join([*self.inputs, *self.nodes])}")
        self._plans.clear()
        return self

    # -- files ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict, name: str = "pipeline") -> "Pipeline":
        """A pipeline from the TOML layout (already parsed)."""
        if not isinstance(data, dict):
            raise UsageError(f"{name}: a pipeline is a table, got {type(data).__name__}")
        p = cls(str(data.get("name", name)))
        unknown = set(data) - {"name", "description", "inputs", "nodes", "outputs", "write"}
        if unknown:
            raise UsageError(f"{p.name}: unknown section(s) {', '.join(sorted(unknown))}; "
                             "expected inputs, nodes, outputs, write")
        if "write" in data:
            _only(data["write"], ("dtype", "compression"), f"{p.name}: write")
            p.set_write(**data["write"])
        for sec in ("inputs", "nodes"):
            if not isinstance(data.get(sec) or {}, dict):
                raise UsageError(f"{p.name}: {sec} must be tables ([{sec}.NAME]), got {data[sec]!r}")
        if not isinstance(data.get("outputs") or [], (list, dict)):
            raise UsageError(f"{p.name}: outputs must be [[outputs]] tables, got {data['outputs']!r}")
        for n, d in (data.get("inputs") or {}).items():
            _only(d, ("channels", "part", "file", "dtype"), f"{p.name}: input {n!r}")
            p.input(n, d.get("channels"), d.get("part"), d.get("file", 0), d.get("dtype"))
        for n, d in (data.get("nodes") or {}).items():
            _only(d, ("effect", "inputs", "params"), f"{p.name}: node {n!r}")
            if "effect" not in d:
                raise UsageError(f"{p.name}: node {n!r} has no effect = \"...\"")
            for k in ("inputs", "params"):
                if not isinstance(d.get(k) or {}, dict):
                    raise UsageError(f"{p.name}: node {n!r}: {k} must be a table "
                                     f"({k} = {{ ... }}), got {d[k]!r}")
            p._new_name(n)
            p.nodes[n] = NodeDecl(n, str(d["effect"]), dict(d.get("inputs") or {}),
                                  dict(d.get("params") or {}))
        outs = data.get("outputs") or []
        if isinstance(outs, dict):
            outs = [outs]
        for d in outs:
            _only(d, ("source", "channels", "file", "dtype", "name"), f"{p.name}: output")
            if "source" not in d:
                raise UsageError(f"{p.name}: an output has no source = \"...\"")
            p.output(d["source"], d.get("channels"), d.get("file", "{out}"), d.get("dtype"), d.get("name"))
        return p

    @classmethod
    def from_toml(cls, path: str | Path) -> "Pipeline":
        """Load a pipeline file (layout in the module docs): a regular UTF-8 TOML file of
        at most :data:`MAX_PIPELINE_BYTES`."""
        import os
        import stat

        path = Path(path)
        try:
            st = os.stat(path)
            if not stat.S_ISREG(st.st_mode):
                raise UsageError(f"cannot read pipeline {path}: not a regular file (a folder, "
                                 "FIFO or device); give a .toml file")
            if st.st_size > MAX_PIPELINE_BYTES:
                raise UsageError(f"pipeline {path} is {st.st_size} bytes; a pipeline file is "
                                 f"at most {MAX_PIPELINE_BYTES // 1024} KiB of TOML")
            with open(path, "rb") as f:
                raw = f.read(MAX_PIPELINE_BYTES + 1)
        except OSError as exc:
            raise UsageError(f"cannot read pipeline {path}: {exc.strerror or exc}") from None
        if len(raw) > MAX_PIPELINE_BYTES:
            raise UsageError(f"pipeline {path} is larger than {MAX_PIPELINE_BYTES // 1024} KiB")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise UsageError(f"{path}: not a text (UTF-8 TOML) file") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise UsageError(f"{path}: not valid TOML: {exc}") from None
        except RecursionError:
            raise UsageError(f"{path}: TOML nested too deeply") from None
        return cls.from_dict(data, path.stem)

    def to_dict(self) -> dict:
        """The TOML layout as a dict (what workers are sent)."""
        return {
            "name": self.name,
            "inputs": {n: {k: v for k, v in asdict(d).items() if k != "name" and v is not None}
                       for n, d in self.inputs.items()},
            "nodes": {n: {"effect": d.effect, "inputs": dict(d.inputs), "params": copy.deepcopy(d.params)}
                      for n, d in self.nodes.items()},
            "outputs": [{k: v for k, v in asdict(o).items() if v is not None} for o in self.outputs],
            **({"write": dict(self.write)} if self.write else {}),
        }

    # -- validation -------------------------------------------------------------------
    def resolve(self, ref: str, where: str) -> tuple[str, str]:
        """A source reference as a value key ``(node, output name)``."""
        if ref in self.inputs:
            return ref, "image"
        if ref in self.nodes:
            spec = registry.get(self.nodes[ref].effect)
            if not spec.outputs:
                raise UsageError(f"{where}: {ref!r} has no outputs")
            return ref, spec.outputs[0]
        node, out = split_ref(ref)
        if node in self.nodes and out is not None:
            spec = registry.get(self.nodes[node].effect)
            if out not in spec.outputs:
                raise UsageError(f"{where}: effect {spec.name!r} of node {node!r} has no output "
                                 f"{out!r}; outputs: {', '.join(spec.outputs)}")
            return node, out
        if node in self.inputs and out in (None, "image"):
            return node, "image"
        names = ", ".join([*self.inputs, *self.nodes]) or "none"
        raise UsageError(f"{where}: unknown source {ref!r}; nodes: {names}")

    def validate(self) -> None:
        """Raise a one-line UsageError for the first problem found; params are converted
        to the types the effects take."""
        for n, d in self.nodes.items():
            where = f"{self.name}: node {n!r}"
            spec = registry.get(d.effect)
            for k in d.inputs:
                if k not in spec.image_params:
                    raise UsageError(f"{where}: effect {d.effect!r} has no image input {k!r}; "
                                     f"inputs: {', '.join(spec.image_params) or 'none'}")
            for k in spec.inputs:
                if k not in d.inputs:
                    raise UsageError(f"{where}: missing input {k!r} of effect {d.effect!r} "
                                     f"(inputs = {{ {k} = \"...\" }})")
            for k, ref in d.inputs.items():
                if not isinstance(ref, str):
                    raise UsageError(f"{where}: input {k!r} must name a source, got {ref!r}")
                self.resolve(ref, f"{where} input {k!r}")
            for k, v in list(d.params.items()):
                if k in spec.image_params:
                    raise UsageError(f"{where}: {k!r} is an image input; put it under inputs")
                d.params[k] = spec.check_param(k, v, where)
        for d in self.inputs.values():
            if d.channels is not None and not (isinstance(d.channels, str) or (
                    isinstance(d.channels, list) and all(isinstance(c, str) for c in d.channels))):
                raise UsageError(f"{self.name}: input {d.name!r}: channels must be a string such as "
                                 f"\"R,G,B\" or a list of names, got {d.channels!r}")
            if d.part is not None and (isinstance(d.part, bool) or not isinstance(d.part, (str, int))):
                raise UsageError(f"{self.name}: input {d.name!r}: part must be a name or an index, got {d.part!r}")
            if not isinstance(d.file, int) or isinstance(d.file, bool) or d.file < 0:
                raise UsageError(f"{self.name}: input {d.name!r}: file must be an index >= 0, got {d.file!r}")
            if d.dtype is not None and d.dtype not in ("float32", "float16", "uint8", "uint16"):
                raise UsageError(f"{self.name}: input {d.name!r}: dtype must be float32, float16, "
                                 f"uint8 or uint16, got {d.dtype!r}")
        if not self.outputs:
            raise UsageError(f"{self.name}: no outputs declared ([[outputs]] source = \"...\")")
        keys = set()
        for o in self.outputs:
            if not isinstance(o.source, str):
                raise UsageError(f"{self.name}: an output's source must name a node, got {o.source!r}")
            if o.channels is not None and not (isinstance(o.channels, str) or (
                    isinstance(o.channels, list) and all(isinstance(c, str) for c in o.channels))):
                raise UsageError(f"{self.name}: output {o.key!r}: channels must be a string such as "
                                 f"\"AO\" or a list of names, got {o.channels!r}")
            if o.name is not None and not isinstance(o.name, str):
                raise UsageError(f"{self.name}: output name must be a string, got {o.name!r}")
            if not isinstance(o.file, str):
                raise UsageError(f"{self.name}: output {o.key!r}: file must be a template string, got {o.file!r}")
            check_template(o.file, f"{self.name}: output {o.key!r}")
            self.resolve(o.source, f"{self.name}: output {o.key!r}")
            if o.key in keys:
                raise UsageError(f"{self.name}: two outputs named {o.key!r}; give one a name")
            keys.add(o.key)
            if o.dtype is not None and o.dtype not in OUTPUT_DTYPES:
                raise UsageError(f"{self.name}: output {o.key!r}: dtype must be one of "
                                 f"{', '.join(OUTPUT_DTYPES)}, got {o.dtype!r}")
        self._check_cycles()

    def _check_cycles(self) -> None:
        state: dict[str, int] = {}  # 1 = on the stack, 2 = done

        def visit(n: str, path: list[str]) -> None:
            if state.get(n) == 2 or n in self.inputs:
                return
            if state.get(n) == 1:
                cyc = path[path.index(n):] + [n]
                raise UsageError(f"{self.name}: cycle {' -> '.join(cyc)}")
            state[n] = 1
            for ref in self.nodes[n].inputs.values():
                visit(self.resolve(ref, n)[0], path + [n])
            state[n] = 2

        for n in self.nodes:
            visit(n, [])

    def check_files(self, paths: Sequence[str | Path], inputs: Sequence[str] | None = None) -> None:
        """ChannelError (one line, listing what the file has) when a needed input's
        channels are not in its file; UsageError when too few files are given."""
        from ..io import resolve_channels  # header only: no pixels are read

        for name in inputs if inputs is not None else list(self.inputs):
            d = self.inputs[name]
            if d.file >= len(paths):
                raise UsageError(f"{self.name}: input {name!r} reads file {d.file} but "
                                 f"{len(paths)} input file(s) were given")
            try:
                resolve_channels(paths[d.file], d.channels, d.part)
            except ChannelError as exc:
                raise ChannelError(f"input {name!r}: {exc}") from None

    # -- scheduling (see .schedule) ---------------------------------------------------
    def plan(self, outputs: Sequence[str] | None = None):
        """The :class:`~.schedule.Plan` for the requested outputs (all when None)."""
        from .schedule import make_plan

        key = tuple(outputs) if outputs is not None else None
        plan = self._plans.get(key)
        if plan is None:
            self.validate()
            plan = make_plan(self, outputs)
            self._plans[key] = plan
        return plan

    def run(self, inputs: dict[str, Any], outputs: Sequence[str] | None = None, device=None,
            free: bool = True):
        """Run on in-memory images (numpy or DeviceImage, by input name).

        Returns a :class:`~.schedule.RunResult`: ``.outputs`` maps output names to numpy
        arrays, ``.stats`` has per-node device time, bytes moved and peak memory. An output
        that descends from a half input comes back half (intermediates are float32), as
        the files written from half sources are.
        """
        from .schedule import execute, narrow_to_half_sources

        plan = self.plan(outputs)
        return narrow_to_half_sources(plan, inputs, execute(plan, inputs, device=device, free=free).wait())

    def __call__(self, **inputs: Any) -> dict[str, Any]:
        return self.run(inputs).outputs

    def run_files(self, in_paths: Sequence[str | Path], out_path: str | Path,
                  outputs: Sequence[str] | None = None, device=None):
        """Read ``in_paths``, run, write the outputs; returns the RunResult."""
        from .schedule import run_frame

        plan = self.plan(outputs)
        self.check_files([str(p) for p in in_paths], plan.inputs)
        return run_frame(plan, in_paths, out_path, device=device)

    def images_from_files(self, in_paths: Sequence[str | Path], out_path: str | Path = "{out}",
                          outputs: Sequence[str] | None = None, device=None) -> dict:
        """Read ``in_paths`` and run, as :meth:`run_files`, but return what would be
        written instead of writing it: output file path -> :class:`~gpgpu_fx.io.Image`
        (stacked outputs with their windows, view and metadata)."""
        from .schedule import execute, output_images, read_inputs

        plan = self.plan(outputs)
        self.check_files([str(p) for p in in_paths], plan.inputs)
        host = read_inputs(plan, in_paths)
        res = execute(plan, host.images, device=device).wait()
        return output_images(plan, res.outputs, host.metas, out_path)

    def __repr__(self) -> str:
        return (f"Pipeline({self.name!r}, inputs={list(self.inputs)}, nodes={list(self.nodes)}, "
                f"outputs={[o.key for o in self.outputs]})")


TEMPLATE_FIELDS = ("out", "dir", "stem", "ext", "name")


def check_template(template: str, where: str) -> None:
    """UsageError unless ``template`` uses only the documented fields, plainly: no
    attribute or index access (``{out.__class__}``), conversion or format spec."""
    bad = None
    try:
        for _, field, spec, conv in string.Formatter().parse(template):
            if field is None:
                continue
            if field not in TEMPLATE_FIELDS or spec or conv:
                bad = "{" + field + (f"!{conv}" if conv else "") + (f":{spec}" if spec else "") + "}"
                break
    except ValueError as exc:
        raise UsageError(f"{where}: bad file template {template!r} ({exc}); use "
                         + ", ".join("{" + f + "}" for f in TEMPLATE_FIELDS)) from None
    if bad is not None:
        raise UsageError(f"{where}: file template {template!r} uses {bad}; only "
                         + ", ".join("{" + f + "}" for f in TEMPLATE_FIELDS) + " are allowed")


def _only(d: Any, keys: tuple[str, ...], where: str) -> None:
    if not isinstance(d, dict):
        raise UsageError(f"{where}: expected a table, got {d!r}")
    extra = set(d) - set(keys)
    if extra:
        raise UsageError(f"{where}: unknown key(s) {', '.join(sorted(extra))}; expected {', '.join(keys)}")
