"""Scheduling a pipeline: which nodes run, in what order, which buffers live when.

Pull-based, as Nuke/OpenFX graphs are: walk back from the requested outputs and keep
only the nodes (and the input channels) they need. Every intermediate stays on the
device as a :class:`~gpgpu_fx.image.DeviceImage`; a buffer goes back to the device pool
right after its last consumer is *enqueued* (the queue is in order, so a later kernel
that reuses it runs after every earlier reader), inputs are uploaded just before their
first consumer, and requested outputs are downloaded with non-blocking copies as soon
as they are produced. The host never waits inside a frame; :meth:`Pending.wait` does,
once, which is what lets a batch keep several frames in flight.

Fusion: :attr:`Plan.groups` lists the chains of ``pointwise`` nodes whose intermediates
have a single consumer and are not requested: the candidates a fused kernel (Halide's
``compute_inline``) would replace. They run node by node today; the plan already knows
them, so a fused path plugs in at :func:`execute` without touching the graph code.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .. import registry
from ..errors import UsageError
from ..image import DeviceImage, _meta_of, aligned_empty, keep_float
from ..runtime import Device, cl, event_ms, get_device
from .graph import OutputDecl, Pipeline, check_template

Key = tuple[str, str]  # (node or input name, output name)


_NP_DTYPES = {"float32": np.float32, "float16": np.float16, "half": np.float16,
              "uint8": np.uint8, "uint16": np.uint16}


@dataclass
class Step:
    """One effect call of a plan."""

    node: str
    spec: registry.EffectSpec
    args: list[tuple[str, Key]]  # (effect parameter, value key): required inputs first
    params: dict[str, Any]
    produces: list[Key]
    uploads: list[str]  # inputs first consumed here (uploaded just before)

    def call(self, values: dict[Key, Any], device: Device):
        pos = [values[k] for p, k in self.args if p in self.spec.inputs]
        kw = {p: values[k] for p, k in self.args if p not in self.spec.inputs}
        if self.spec.takes_device:
            kw["device"] = device
        if not self.spec.inputs and "to_device" in self.spec.params and "to_device" not in self.params:
            kw.setdefault("to_device", True)  # a generator's output stays on the device
        return self.spec.func(*pos, **kw, **self.params)


@dataclass
class Plan:
    """What :func:`execute` runs: the needed steps in order and the value lifetimes."""

    pipeline: Pipeline
    steps: list[Step]
    inputs: list[str]            # needed input nodes
    device_inputs: list[str]     # those a node consumes (the rest go straight to a file)
    outputs: list[OutputDecl]    # requested outputs
    out_keys: dict[str, Key]     # output name -> value key
    consumers: dict[Key, int]    # node uses + downloads of each value
    groups: list[list[str]] = field(default_factory=list)

    def explain(self) -> str:
        """The schedule in words (``gpgpu-fx run --explain``)."""
        lines = [f"reads: {', '.join(self.inputs) or 'nothing'}"]
        for s in self.steps:
            ins = ", ".join(f"{p}={k[0]}" for p, k in s.args)
            lines.append(f"run {s.node} ({s.spec.name}: {ins})")
        lines.append(f"writes: {', '.join(self.out_keys)}")
        if self.groups:
            lines.append("fusable pointwise chains: " + "; ".join(" -> ".join(g) for g in self.groups))
        skipped = [n for n in self.pipeline.nodes if n not in {s.node for s in self.steps}]
        if skipped:
            lines.append(f"not needed: {', '.join(skipped)}")
        return "\n".join(lines)


def make_plan(p: Pipeline, outputs: Sequence[str] | None = None) -> Plan:
    """Walk back from the requested outputs (all when None) to what they need."""
    decls = p.outputs
    if outputs is not None:
        by = {o.key: o for o in p.outputs}
        missing = [o for o in outputs if o not in by]
        if missing:
            raise UsageError(f"{p.name}: no output {', '.join(missing)}; outputs: {', '.join(by)}")
        decls = [by[o] for o in outputs]
    out_keys = {o.key: p.resolve(o.source, f"output {o.key!r}") for o in decls}
    order: list[str] = []
    seen: set[str] = set()
    inputs: list[str] = []

    def visit(name: str) -> None:
        if name in seen:
            return
        seen.add(name)
        if name in p.inputs:
            inputs.append(name)
            return
        for ref in p.nodes[name].inputs.values():
            visit(p.resolve(ref, name)[0])
        order.append(name)

    for k in out_keys.values():
        visit(k[0])
    consumers: dict[Key, int] = {}
    steps: list[Step] = []
    uploaded: set[str] = set()
    for n in order:
        d = p.nodes[n]
        spec = registry.get(d.effect)
        args = [(k, p.resolve(d.inputs[k], n)) for k in spec.image_params if k in d.inputs]
        ups = []
        for _, key in args:
            consumers[key] = consumers.get(key, 0) + 1
            if key[0] in p.inputs and key[0] not in uploaded:
                uploaded.add(key[0])
                ups.append(key[0])
        steps.append(Step(n, spec, args, dict(d.params), [(n, o) for o in spec.outputs], ups))
    for k in out_keys.values():
        consumers[k] = consumers.get(k, 0) + 1
    plan = Plan(p, steps, inputs, [i for i in inputs if i in uploaded], decls, out_keys, consumers)
    plan.groups = _fusable(plan)
    return plan


def _fusable(plan: Plan) -> list[list[str]]:
    """Chains of pointwise steps linked by single-use, unrequested intermediates."""
    requested = set(plan.out_keys.values())
    by_node = {s.node: s for s in plan.steps}
    groups: list[list[str]] = []
    member: dict[str, list[str]] = {}
    for s in plan.steps:
        if not s.spec.pointwise:
            continue
        link = None
        for _, k in s.args:
            prev = by_node.get(k[0])
            if (prev is not None and prev.spec.pointwise and plan.consumers.get(k, 0) == 1
                    and k not in requested):
                link = k[0]
                break
        if link is not None and link in member:
            member[link].append(s.node)
            member[s.node] = member[link]
        else:
            g = [s.node]
            groups.append(g)
            member[s.node] = g
    return [g for g in groups if len(g) > 1]


# -- execution ------------------------------------------------------------------------

@dataclass
class NodeStat:
    name: str
    effect: str
    device_ms: float = 0.0
    host_ms: float = 0.0
    kernels: int = 0


@dataclass
class RunStats:
    """What ``--stats`` prints for one run (a batch sums them)."""

    nodes: list[NodeStat] = field(default_factory=list)
    bytes_up: int = 0
    bytes_down: int = 0
    transfer_ms: float = 0.0
    peak_bytes: int = 0
    pool_allocations: int = 0
    wall_ms: float = 0.0
    read_ms: float = 0.0
    write_ms: float = 0.0
    bytes_read: int = 0
    host_round_trips: list[str] = field(default_factory=list)
    fusable: list[list[str]] = field(default_factory=list)

    @property
    def device_ms(self) -> float:
        return sum(n.device_ms for n in self.nodes)

    def merge(self, other: "RunStats") -> None:
        """Add another frame's numbers (per-node times summed by node name)."""
        by = {n.name: n for n in self.nodes}
        for n in other.nodes:
            if n.name in by:
                by[n.name].device_ms += n.device_ms
                by[n.name].host_ms += n.host_ms
                by[n.name].kernels += n.kernels
            else:
                self.nodes.append(replace(n))
        for f in ("bytes_up", "bytes_down", "transfer_ms", "wall_ms", "read_ms", "write_ms", "bytes_read"):
            setattr(self, f, getattr(self, f) + getattr(other, f))
        self.peak_bytes = max(self.peak_bytes, other.peak_bytes)
        self.pool_allocations = max(self.pool_allocations, other.pool_allocations)
        self.host_round_trips = sorted(set(self.host_round_trips) | set(other.host_round_trips))
        self.fusable = self.fusable or other.fusable

    def format(self, frames: int = 1) -> str:
        per = f" (sum over {frames} frames)" if frames > 1 else ""
        w = max([len(n.name) for n in self.nodes] + [4])
        lines = [f"{'node':<{w}}  {'effect':<20} {'kernels':>7} {'device ms':>10} {'host ms':>8}{per}"]
        for n in self.nodes:
            lines.append(f"{n.name:<{w}}  {n.effect:<20} {n.kernels:>7} {n.device_ms:>10.2f} {n.host_ms:>8.2f}")
        lines.append(f"{'total':<{w}}  {'':<20} {sum(n.kernels for n in self.nodes):>7} "
                     f"{self.device_ms:>10.2f}")
        mb = 1024 * 1024
        lines.append(f"host->device {self.bytes_up / mb:.2f} MiB, device->host {self.bytes_down / mb:.2f} MiB "
                     f"(transfer commands {self.transfer_ms:.2f} ms; CPU devices map outputs, no copy); read from files {self.bytes_read / mb:.2f} MiB "
                     f"in {self.read_ms:.1f} ms, writes {self.write_ms:.1f} ms")
        lines.append(f"peak device memory {self.peak_bytes / mb:.2f} MiB "
                     f"({self.pool_allocations} pooled buffers allocated); wall {self.wall_ms:.1f} ms")
        if self.host_round_trips:
            lines.append(f"host round trips (effect returned numpy): {', '.join(self.host_round_trips)}")
        if self.fusable:
            lines.append("fusable pointwise chains: " + "; ".join(" -> ".join(g) for g in self.fusable))
        return "\n".join(lines)


@dataclass
class RunResult:
    outputs: dict[str, np.ndarray]
    stats: RunStats


class Pending:
    """A frame whose work is enqueued; :meth:`wait` blocks once and gives the result."""

    def __init__(self, plan: Plan, device: Device, t0: float, base: int):
        self.plan = plan
        self.device = device
        self.t0 = t0
        self.base = base
        self.downloads: list[tuple[str, np.ndarray, Any]] = []
        self.host_outputs: dict[str, np.ndarray] = {}
        self.node_events: list[tuple[NodeStat, list]] = []
        self.transfer_events: list = []
        self.keep: list = []  # host arrays non-blocking copies still read or write
        self.stats = RunStats(fusable=plan.groups)
        self._result: RunResult | None = None

    def wait(self) -> RunResult:
        if self._result is not None:
            return self._result
        outs = dict(self.host_outputs)
        for key, host, evt in self.downloads:
            self.device.wait(evt)
            outs[key] = host
        st = self.stats
        for ns, rec in self.node_events:
            ns.device_ms = sum(event_ms(e) for _, e in rec)
            ns.kernels = len(rec)
            st.nodes.append(ns)
        st.transfer_ms = sum(event_ms(e) for e in self.transfer_events)
        st.wall_ms = (time.perf_counter() - self.t0) * 1e3
        pool = self.device.pool
        st.peak_bytes = max(st.peak_bytes, pool.peak - self.base)
        st.pool_allocations = pool.allocations
        self.keep.clear()
        self._result = RunResult({o.key: outs[o.key] for o in self.plan.outputs}, st)
        return self._result


def execute(plan: Plan, inputs: dict[str, Any], device: Device | None = None, free: bool = True,
            reset_peak: bool = True) -> Pending:
    """Enqueue one run of ``plan`` on ``inputs`` (numpy or DeviceImage by input name).

    ``free=False`` keeps every intermediate until the end (to measure what freeing
    saves). ``reset_peak`` restarts the pool's peak counter (off in a batch, where
    frames overlap and the peak is the batch's).
    """
    missing = [n for n in plan.inputs if n not in inputs]
    if missing:
        raise UsageError(f"{plan.pipeline.name}: no image given for input(s) {', '.join(missing)}")
    if device is None:
        given = [v for v in inputs.values() if isinstance(v, DeviceImage)]
        device = given[0].device if given else get_device()
    dev = device
    t0 = time.perf_counter()
    if reset_peak:
        dev.pool.reset_peak()
    pend = Pending(plan, dev, t0, dev.pool.in_use)
    st = pend.stats
    values: dict[Key, Any] = {}
    live: dict[int, list] = {}  # id(DeviceImage) -> [image, remaining uses, ours]
    kept: list = []
    callers = {id(v) for v in inputs.values() if isinstance(v, DeviceImage)}  # caller's, not ours
    requested: dict[Key, list[str]] = {}  # one value may feed several outputs
    for name, k in plan.out_keys.items():
        requested.setdefault(k, []).append(name)

    def hold(key: Key, img: DeviceImage, ours: bool) -> None:
        values[key] = img
        ent = live.setdefault(id(img), [img, 0, ours])
        ent[1] += plan.consumers.get(key, 0)
        if ent[1] == 0:
            drop(img)

    def drop(img: DeviceImage) -> None:
        ent = live.pop(id(img), None)
        if ent is not None and ent[2]:
            if free:
                img.release()
            else:
                kept.append(img)

    def used(key: Key) -> None:
        img = values[key]
        ent = live.get(id(img))
        if ent is not None:
            ent[1] -= 1
            if ent[1] <= 0:
                drop(img)

    def download(key: Key, img: DeviceImage) -> None:
        ent = live.get(id(img))
        if dev.is_cpu and free and ent is not None and ent[2]:
            # CPU device: map instead of copy (no memcpy); the array owns the buffer
            # until it is collected, then unmaps and gives it back to the pool.
            host, evt = _mapped(dev, img)
            ent[2] = False
        else:
            host = aligned_empty(img.shape, img.dtype)
            evt = cl.enqueue_copy(dev.queue, host, img.buffer, is_blocking=False)
        pend.transfer_events.append(evt)
        st.bytes_down += img.nbytes
        for name in requested[key]:
            pend.downloads.append((name, host, evt))
            used(key)

    def upload(arr: Any) -> DeviceImage:
        if isinstance(arr, DeviceImage):
            return arr
        meta = _meta_of(arr)  # an input read from a file: effects see its colour space, windows
        arr = np.ascontiguousarray(np.asarray(arr))
        img = DeviceImage(arr.shape, arr.dtype, dev, meta=meta)
        evt = cl.enqueue_copy(dev.queue, img.buffer, arr, is_blocking=False)
        pend.keep.append(arr)
        pend.transfer_events.append(evt)
        st.bytes_up += arr.nbytes
        return img

    # inputs no node consumes go from the host straight to the outputs
    for name in plan.inputs:
        key = (name, "image")
        if name not in plan.device_inputs and key in requested:
            v = inputs[name]
            for out in requested[key]:
                pend.host_outputs[out] = v.to_numpy() if isinstance(v, DeviceImage) else np.asarray(v)
    for step in plan.steps:
        for name in step.uploads:
            src = inputs[name]
            img = upload(src)
            hold((name, "image"), img, ours=not isinstance(src, DeviceImage))
            if (name, "image") in requested:
                download((name, "image"), img)
        ns = NodeStat(step.node, step.spec.name)
        h0 = time.perf_counter()
        with dev.record() as rec, keep_float():  # intermediates stay float32; files go back to half
            res = step.call(values, dev)
            res = res if len(step.produces) > 1 else (res,)
            if len(res) != len(step.produces):
                raise UsageError(f"node {step.node!r}: effect {step.spec.name!r} returned "
                                 f"{len(res)} results for outputs {step.spec.outputs}")
            imgs = []
            for r in res:
                if not isinstance(r, DeviceImage):  # an effect without a device path
                    st.host_round_trips.append(step.node)
                    r = upload(r)
                imgs.append(r)
        ns.host_ms = (time.perf_counter() - h0) * 1e3
        pend.node_events.append((ns, rec))
        for key, img in zip(step.produces, imgs):
            hold(key, img, ours=id(img) not in callers)
            if key in requested:
                download(key, img)
        for _, key in step.args:
            used(key)
    pend.keep.append(kept)
    return pend


class HostView(np.ndarray):
    """A requested output mapped from a device buffer (CPU devices): the buffer stays
    out of the pool while this array (or a view of it) lives."""


def _unmap(memmap, img: DeviceImage, queue) -> None:
    memmap.release(queue)  # enqueued before any later reuse of the buffer
    img.release()


def _mapped(dev: Device, img: DeviceImage):
    arr, evt = cl.enqueue_map_buffer(dev.queue, img.buffer, cl.map_flags.READ, 0, img.shape,
                                     img.dtype, is_blocking=False)
    view = arr.view(HostView)
    weakref.finalize(view, _unmap, arr.base, img, dev.queue)
    return view, evt


# -- files ------------------------------------------------------------------------------

@dataclass
class HostInputs:
    images: dict[str, np.ndarray]
    metas: dict[str, Any]
    read_ms: float
    nbytes: int


def read_inputs(plan: Plan, paths: Sequence[str | Path]) -> HostInputs:
    """Read the channels the plan's inputs need, and nothing else."""
    from ..io import read_image

    t0 = time.perf_counter()
    images, metas = {}, {}
    for name in plan.inputs:
        d = plan.pipeline.inputs[name]
        if d.file >= len(paths):
            raise UsageError(f"{plan.pipeline.name}: input {name!r} reads file {d.file} but "
                             f"{len(paths)} input file(s) were given")
        img = read_image(paths[d.file], d.channels, d.part, _NP_DTYPES.get(d.dtype) if d.dtype else None)
        images[name] = img  # an Image: its .meta reaches the effects
        metas[name] = img.meta
    return HostInputs(images, metas, (time.perf_counter() - t0) * 1e3,
                      sum(a.nbytes for a in images.values()))


def output_files(plan: Plan, out_path: str | Path) -> dict[str, list[OutputDecl]]:
    """Output file path -> the outputs stacked into it, from the ``file`` templates."""
    out = Path(out_path)
    subs = {"out": str(out), "dir": str(out.parent), "stem": out.stem, "ext": out.suffix, "name": out.name}
    files: dict[str, list[OutputDecl]] = {}
    for o in plan.outputs:
        check_template(o.file, f"output {o.key!r}")
        path = o.file.format(**subs)
        files.setdefault(path, []).append(o)
    return files


def _origin(plan: Plan, key: Key) -> str | None:
    """The input node a value descends from through first inputs (for names, windows)."""
    p = plan.pipeline
    name = key[0]
    for _ in range(len(p.nodes) + 1):
        if name in p.inputs:
            return name
        d = p.nodes[name]
        spec = registry.get(d.effect)
        first = next((d.inputs[k] for k in spec.image_params if k in d.inputs), None)
        if first is None:
            return None
        name = p.resolve(first, name)[0]
    return None


def _default_names(n: int) -> list[str]:
    return {1: ["Y"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}.get(n, [f"C{i}" for i in range(n)])


def _half_source(plan: Plan, o: OutputDecl, metas: dict) -> bool:
    """Whether the input an output descends from is stored as half in its file."""
    src = _origin(plan, plan.out_keys[o.key])
    meta = metas.get(src) if src else None
    return bool(meta is not None and meta.formats and all(f == "half" for f in meta.formats))


def narrow_to_half_sources(plan: Plan, inputs: dict[str, Any], res: RunResult) -> RunResult:
    """Half in, half out for in-memory runs: float32 outputs whose origin input was given
    as half (numpy float16 or a half DeviceImage) are rounded to half."""
    for o in plan.outputs:
        src = _origin(plan, plan.out_keys[o.key])
        a = res.outputs[o.key]
        given = inputs.get(src) if src else None
        if (given is not None and np.dtype(getattr(given, "dtype", np.float32)) == np.float16
                and np.asarray(a).dtype == np.float32):
            res.outputs[o.key] = np.asarray(a).astype(np.float16)
    return res


def channel_names(plan: Plan, o: OutputDecl, arr: np.ndarray, metas: dict) -> list[str]:
    """Declared names, else the origin input's names when the count matches, else defaults."""
    n = 1 if arr.ndim == 2 else arr.shape[2]
    names = o.channel_list()
    if names is not None:
        if len(names) != n:
            raise UsageError(f"output {o.key!r} has {n} channel(s) but {len(names)} name(s) "
                             f"were declared ({', '.join(names)})")
        return names
    src = _origin(plan, plan.out_keys[o.key])
    meta = metas.get(src) if src else None
    if meta is not None and len(meta.channels) == n:
        return list(meta.channels)
    return _default_names(n)


def output_images(plan: Plan, outputs: dict[str, np.ndarray], metas: dict,
                  out_path: str | Path) -> dict[str, Any]:
    """Output file path -> the :class:`~gpgpu_fx.io.Image` written there: the outputs
    stacked into it, with the declared pixel type, the channel names, and the data and
    display windows, view and attributes of the input it descends from."""
    from ..io import Image, ImageMeta

    files = {}
    for path, decls in output_files(plan, out_path).items():
        arrays, names = [], []
        for o in decls:
            a = np.asarray(outputs[o.key])
            if o.dtype:
                a = a.astype(_NP_DTYPES[o.dtype])
            elif a.dtype == np.float32 and _half_source(plan, o, metas):
                a = a.astype(np.float16)  # half in, half out
            names += channel_names(plan, o, a, metas)
            arrays.append(a if a.ndim == 3 else a[:, :, None])
        shapes = {a.shape[:2] for a in arrays}
        if len(shapes) > 1:
            raise UsageError(f"{path}: outputs {', '.join(o.key for o in decls)} differ in size "
                             f"({', '.join(map(str, shapes))}); write them to separate files")
        dt = np.result_type(*arrays)
        stacked = arrays[0] if len(arrays) == 1 else np.concatenate([a.astype(dt) for a in arrays], axis=2)
        if stacked.shape[2] == 1:
            stacked = stacked[:, :, 0]
        src = _origin(plan, plan.out_keys[decls[0].key])
        meta = metas.get(src) if src else None
        if meta is not None:
            meta = replace(meta, channels=list(names), part=None, formats=[],
                           attributes=dict(meta.attributes))
        else:
            meta = ImageMeta(channels=list(names))
        files[path] = Image(stacked, meta)
    return files


def write_outputs(plan: Plan, outputs: dict[str, np.ndarray], metas: dict, out_path: str | Path) -> float:
    """Write every output file (atomically, verified); returns the ms spent. The
    pipeline's ``write`` options (``dtype``, ``compression``: the CLI's -d and
    --compression) apply to every file."""
    from ..io import write_image

    t0 = time.perf_counter()
    opts = dict(getattr(plan.pipeline, "write", None) or {})
    for path, img in output_images(plan, outputs, metas, out_path).items():
        write_image(path, img, channels=img.meta.channels, **opts)
    return (time.perf_counter() - t0) * 1e3


def outputs_valid(plan: Plan, out_path: str | Path) -> bool:
    """True when every output file of a frame exists and reads back whole, with the
    declared channel names (what ``--resume`` trusts)."""
    from ..errors import GpgpuFxError
    from ..io import read_image

    for path, decls in output_files(plan, out_path).items():
        if not Path(path).is_file():
            return False
        try:
            img = read_image(path)
        except GpgpuFxError:
            return False
        want = [c for o in decls for c in (o.channel_list() or [])]
        if want and not set(want) <= set(img.meta.channels):
            return False
    return True


def run_frame(plan: Plan, in_paths: Sequence[str | Path], out_path: str | Path,
              device: Device | None = None) -> RunResult:
    """Read, run and write one frame (what a batch worker or the naive loop does)."""
    host = read_inputs(plan, in_paths)
    return finish_frame(plan, execute(plan, host.images, device=device), host, out_path)


def finish_frame(plan: Plan, pend: Pending, host: HostInputs, out_path: str | Path) -> RunResult:
    """Wait for a frame's downloads, write its files, and fill in the I/O statistics."""
    res = pend.wait()
    res.stats.write_ms = write_outputs(plan, res.outputs, host.metas, out_path)
    res.stats.read_ms, res.stats.bytes_read = host.read_ms, host.nbytes
    return res
