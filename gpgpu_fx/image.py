"""Device-resident images and the numpy <-> device boundary every effect shares.

A :class:`DeviceImage` is a row-major ``H x W`` or ``H x W x C`` array in an OpenCL
buffer. Effects take numpy arrays (and return numpy) or DeviceImages (and return
DeviceImages without a host round trip); :class:`EffectIO` makes that one line in each
effect.

Every registered effect is called through :func:`effect_call` (the registry wraps it
once), which does for all of them what no effect repeats:

- **metadata**: an input with ``.meta`` (an :class:`~gpgpu_fx.io.Image` from
  ``read_image``, or a DeviceImage uploaded from one) gives outputs with the same
  ``.meta`` (windows, part, view, attributes, colour space), channel names adjusted
  when the channel count changes;
- **half float**: a float16 input (numpy or DeviceImage) of an effect whose kernels read
  float32 only is widened (on the device for a DeviceImage: ``vload_half``), and its
  float32 outputs are narrowed back (``vstore_half``): half in, half out. Inside a
  pipeline (:func:`keep_float`) intermediates stay float32 and only the written files
  go back to half, so chained effects do not round to half between nodes;
- **float64** numpy input is rounded to float32 (the kernels compute in float32; results
  are float32);
- **pyopencl.array.Array** input is taken as a DeviceImage without a copy (same
  context) and outputs come back as ``pyopencl.array.Array``;
- **empty arrays** (a zero in the shape) are refused with a one-line UsageError.
"""

from __future__ import annotations

import contextvars
import functools
import inspect
import weakref
from contextlib import contextmanager
from typing import Any, Callable

import numpy as np

from .errors import UsageError
from .runtime import Device, chunk_grid, cl, get_device

_IMAGE_TYPES = tuple(np.dtype(t) for t in (np.uint8, np.uint16, np.float16, np.float32, np.float64))
_CONVERT = {(np.dtype(np.float16), np.dtype(np.float32)): "half_to_float",
            (np.dtype(np.float32), np.dtype(np.float16)): "float_to_half"}

_ALIGN = 4096  # page alignment lets PoCL use a host pointer without copying


def aligned_empty(shape, dtype) -> np.ndarray:
    """An uninitialised numpy array whose data starts on a page boundary."""
    dtype = np.dtype(dtype)
    n = int(np.prod(shape)) * dtype.itemsize
    raw = np.empty(n + _ALIGN, np.uint8)
    off = (-raw.ctypes.data) % _ALIGN
    return raw[off : off + n].view(dtype).reshape(shape)


class DeviceImage:
    """An image held in a device buffer.

    Parameters
    ----------
    shape
        ``(H, W)`` or ``(H, W, C)``.
    dtype
        numpy dtype of one channel value.
    device
        Owning :class:`~gpgpu_fx.runtime.Device`; the default device when omitted.
    buffer
        An existing ``cl.Buffer`` to wrap (not pooled); a pooled one is allocated when
        omitted and given back to the pool when the image is released or collected.
    host
        A numpy array the buffer aliases (zero-copy on CPU devices), if any.
    meta
        The :class:`~gpgpu_fx.io.ImageMeta` of the file the pixels came from (windows,
        channel names, attributes), or None; effects pass it on to their outputs and
        :meth:`to_numpy` returns an :class:`~gpgpu_fx.io.Image` carrying it.
    """

    def __init__(self, shape, dtype, device: Device | None = None, buffer=None, host=None, meta=None,
                 keep=None):
        self.shape = tuple(int(s) for s in shape)
        if len(self.shape) not in (2, 3):
            raise UsageError(f"images are H x W or H x W x C, got shape {self.shape}")
        if min(self.shape) <= 0:
            raise UsageError(f"cannot hold an empty image (shape {self.shape})")
        self.dtype = np.dtype(dtype)
        self.device = device or get_device()
        self.host = host
        self.meta = meta
        self._pooled = pooled = buffer is None
        self.buffer = self.device.alloc(self.nbytes) if pooled else buffer
        # What queued commands may still read when the image is dropped: a wrapped buffer,
        # the host memory it aliases, the source of a non-blocking upload (``keep``). The
        # device holds them until its queue has passed that point; a pooled buffer goes
        # back to the pool at once (the in-order queue orders its next use after).
        held = tuple(o for o in (None if pooled else buffer, host, keep) if o is not None)
        self._finalizer = weakref.finalize(self, _drop, self.device, self.buffer if pooled else None,
                                           self.nbytes, held)

    # -- shape helpers ----------------------------------------------------------------
    @property
    def height(self) -> int:
        return self.shape[0]

    @property
    def width(self) -> int:
        return self.shape[1]

    @property
    def channels(self) -> int:
        return self.shape[2] if len(self.shape) == 3 else 1

    @property
    def nbytes(self) -> int:
        return int(np.prod(self.shape)) * self.dtype.itemsize

    def __repr__(self) -> str:
        return f"DeviceImage(shape={self.shape}, dtype={self.dtype.name}, device={self.device.info.name!r})"

    # -- construction -----------------------------------------------------------------
    @classmethod
    def empty(cls, shape, dtype, device: Device | None = None, zero: bool = False, host_backed: bool = False) -> "DeviceImage":
        """A new image; ``zero`` fills it with zeros, ``host_backed`` aliases a numpy array
        on CPU devices so :meth:`to_numpy` costs no copy."""
        device = device or get_device()
        if host_backed and device.is_cpu:
            host = aligned_empty(shape, dtype)
            if zero:
                host[...] = 0
            buf = cl.Buffer(device.context, cl.mem_flags.READ_WRITE | cl.mem_flags.USE_HOST_PTR, hostbuf=host)
            return cls(shape, dtype, device, buffer=buf, host=host)
        img = cls(shape, dtype, device)
        if zero:
            device.fill_zero(img.buffer, img.nbytes)
        return img

    @classmethod
    def from_numpy(cls, arr: np.ndarray, device: Device | None = None, zero_copy: bool | None = None) -> "DeviceImage":
        """Upload ``arr``. On a CPU device an aligned C-contiguous array is wrapped
        without a copy (``zero_copy=None`` decides by itself); the array must then stay
        unchanged while the image is in use."""
        device = device or get_device()
        meta = _meta_of(arr)
        arr = np.asarray(arr)
        if arr.ndim not in (2, 3):
            raise UsageError(f"images are H x W or H x W x C arrays, got shape {arr.shape}")
        if arr.size == 0:
            raise UsageError(f"cannot upload an empty image (shape {arr.shape})")
        if zero_copy is None:
            # numpy gives 16-byte alignment; PoCL uses such a pointer in place (measured: no copy)
            zero_copy = device.is_cpu and arr.flags.c_contiguous and arr.ctypes.data % 16 == 0 and arr.nbytes > 0
        if zero_copy:
            buf = cl.Buffer(device.context, cl.mem_flags.READ_ONLY | cl.mem_flags.USE_HOST_PTR, hostbuf=arr)
            return cls(arr.shape, arr.dtype, device, buffer=buf, host=arr, meta=meta)
        arr = np.ascontiguousarray(arr)
        img = cls(arr.shape, arr.dtype, device, meta=meta, keep=arr)  # the copy reads it later
        cl.enqueue_copy(device.queue, img.buffer, arr, is_blocking=False)
        return img

    @classmethod
    def copied(cls, arr: np.ndarray, device: Device | None = None) -> "DeviceImage":
        """A device copy of ``arr`` made before this returns (``COPY_HOST_PTR``): the
        array may be freed or changed at once, whatever is still queued."""
        device = device or get_device()
        arr = np.ascontiguousarray(arr)
        buf = cl.Buffer(device.context, cl.mem_flags.READ_WRITE | cl.mem_flags.COPY_HOST_PTR, hostbuf=arr)
        return cls(arr.shape, arr.dtype, device, buffer=buf, meta=_meta_of(arr))

    @classmethod
    def from_cl_array(cls, arr, device: Device | None = None) -> "DeviceImage":
        """A ``pyopencl.array.Array`` as a DeviceImage: its buffer, without a copy, when it
        is C-contiguous, starts at offset 0 and lives in ``device``'s context; otherwise
        copied (through the host when the context differs)."""
        device = device or get_device()
        shape = tuple(arr.shape)
        if len(shape) not in (2, 3):
            raise UsageError(f"images are H x W or H x W x C arrays, got shape {shape}")
        if min(shape) <= 0:
            raise UsageError(f"cannot take an empty image (shape {shape})")
        same = arr.context.int_ptr == device.context.int_ptr
        if same and arr.flags.c_contiguous and arr.offset == 0:
            return cls(shape, arr.dtype, device, buffer=arr.base_data, keep=arr)
        if same and arr.flags.c_contiguous:
            img = cls(shape, arr.dtype, device)
            cl.enqueue_copy(device.queue, img.buffer, arr.base_data, src_offset=arr.offset,
                            byte_count=img.nbytes)
            return img
        return cls.from_numpy(np.ascontiguousarray(arr.get()), device, zero_copy=False)

    def to_cl_array(self):
        """This image as a ``pyopencl.array.Array`` on the same buffer (no copy); the
        buffer leaves the pool and lives as long as the array."""
        import pyopencl.array as cla

        if self._finalizer.alive:
            self._finalizer.detach()  # the array keeps the buffer (and whatever it aliases)
            if self._pooled:
                self.device.disown(self.nbytes)
        return cla.Array(self.device.queue, self.shape, self.dtype, data=self.buffer)

    def to_numpy(self) -> np.ndarray:
        """Download (waits for the queue; Ctrl-C is honoured while it waits). With
        ``meta`` set, an :class:`~gpgpu_fx.io.Image` carrying it."""
        if self.host is not None and self.device.is_cpu:
            # Mapping a USE_HOST_PTR buffer makes the host copy coherent without a memcpy.
            mapped, evt = cl.enqueue_map_buffer(
                self.device.queue, self.buffer, cl.map_flags.READ, 0, self.shape, self.dtype,
                is_blocking=False)
            self.device.wait(evt)
            out = self.host if mapped.ctypes.data == self.host.ctypes.data else mapped.copy()
            mapped.base.release(self.device.queue)
        else:
            out = np.empty(self.shape, self.dtype)
            self.device.wait(cl.enqueue_copy(self.device.queue, out, self.buffer, is_blocking=False))
        if self.meta is not None:
            from .io import Image

            return Image(out, self.meta)
        return out

    def __array__(self, dtype=None, copy=None):
        """``np.asarray(img)`` downloads it (numpy's array protocol)."""
        out = np.asarray(self.to_numpy())
        return out if dtype is None else out.astype(dtype)

    def astype(self, dtype) -> "DeviceImage":
        """This image converted on the device: float16 <-> float32 (``vload_half`` /
        ``vstore_half``, round to nearest even). The same dtype returns ``self``."""
        dtype = np.dtype(dtype)
        if dtype == self.dtype:
            return self
        name = _CONVERT.get((self.dtype, dtype))
        if name is None:
            raise UsageError(f"no device conversion from {self.dtype} to {dtype}; "
                             "convert on the host (to_numpy().astype(...))")
        out = DeviceImage.empty(self.shape, dtype, self.device)
        out.meta = self.meta
        n = int(np.prod(self.shape))
        gsz, lsz, chunk = chunk_grid(n, self.device)
        self.device.launch(self.device.kernel("convert.cl", name), gsz, lsz, self.buffer,
                           out.buffer, np.int32(n), np.int32(chunk), label=name)
        return out

    def release(self) -> None:
        """Give the buffer back to the pool now (the image must not be used after)."""
        self._finalizer()

    def like(self, dtype=None, channels: int | None = None, zero: bool = False, host_backed: bool = False) -> "DeviceImage":
        """A new image of the same height and width."""
        if channels is None:
            shape = self.shape
        else:
            shape = self.shape[:2] if channels == 1 else (*self.shape[:2], channels)
        return DeviceImage.empty(shape, dtype or self.dtype, self.device, zero=zero, host_backed=host_backed)


def _drop(device: Device, pooled, nbytes: int, held: tuple) -> None:
    if pooled is not None:
        device.release(pooled, nbytes)
    if held:
        device.hold_until_done(held)


class EffectIO:
    """The numpy-or-device boundary of one effect call.

    ``io = EffectIO(img)``; ``io.image`` is the input as a DeviceImage;
    ``io.output(shape, dtype)`` makes the output (host-backed when the caller gave
    numpy); ``io.result(out)`` returns numpy or the DeviceImage, matching the input.
    """

    def __init__(self, img: Any, device: Device | None = None, name: str = "image"):
        self.numpy_in = not isinstance(img, DeviceImage)
        self.image = _on_device(img, device, name)
        self.device = self.image.device

    def input(self, img: Any, name: str = "image") -> DeviceImage:
        """Bring a further input to the same device. When the call returns a DeviceImage
        (it does not wait for its kernels), a numpy input is copied now rather than
        wrapped: a temporary array could otherwise be freed before a kernel reads it."""
        return _on_device(img, self.device, name, copy=not self.numpy_in)

    def output(self, shape, dtype, zero: bool = False) -> DeviceImage:
        return DeviceImage.empty(shape, dtype, self.device, zero=zero, host_backed=self.numpy_in)

    def result(self, out: DeviceImage):
        return out.to_numpy() if self.numpy_in else out


def _on_device(img: Any, device: Device | None, name: str, copy: bool = False) -> DeviceImage:
    """``img`` as a DeviceImage (uploaded when it is an array, copied rather than wrapped
    with ``copy``), with a named shape error."""
    if isinstance(img, DeviceImage):
        return img
    if _is_cl_array(img):
        return DeviceImage.from_cl_array(img, device)
    arr = np.asarray(img)
    if arr.ndim not in (2, 3):
        raise UsageError(f"{name} must be H x W or H x W x C, got shape {arr.shape}")
    if arr.size == 0:
        raise UsageError(f"{name} is empty (shape {arr.shape})")
    if copy:
        return DeviceImage.copied(arr, device)
    return DeviceImage.from_numpy(img if _meta_of(img) is not None else arr, device)


def as_numpy(img: Any) -> np.ndarray:
    """numpy view of an array or a DeviceImage (downloads the latter; an Image keeps
    its ``.meta``)."""
    if isinstance(img, DeviceImage):
        return img.to_numpy()
    if _is_cl_array(img):
        return img.get()
    return img if isinstance(img, np.ndarray) else np.asarray(img)


def _is_cl_array(obj: Any) -> bool:
    return type(obj).__module__.startswith("pyopencl") and hasattr(obj, "base_data")


def _meta_of(obj: Any):
    """The ImageMeta an array or DeviceImage carries, or None."""
    from .io import ImageMeta

    m = getattr(obj, "meta", None)
    return m if isinstance(m, ImageMeta) else None


# -- the boundary every registered effect is called through -----------------------------

_NARROW = contextvars.ContextVar("gpgpu_fx_narrow_half", default=True)


@contextmanager
def keep_float():
    """Inside this block (this thread), effects given half images return float32 instead
    of narrowing back to half: what a pipeline wants for its intermediates."""
    tok = _NARROW.set(False)
    try:
        yield
    finally:
        _NARROW.reset(tok)


class _Boundary:
    """One effect call's input normalisation and output finishing (see module docs)."""

    def __init__(self, reads_half: bool | tuple[str, ...]):
        self.reads_half = reads_half
        self.meta = None
        self.half = False
        self.cl_out = False
        self.primary_seen = False
        self.temps: list[DeviceImage] = []
        self.given: set[int] = set()
        self.narrow = True

    def take(self, v: Any, name: str) -> Any:
        native = self.reads_half is True or (isinstance(self.reads_half, tuple) and name in self.reads_half)
        primary = not self.primary_seen
        self.primary_seen = True
        if _is_cl_array(v):
            v = DeviceImage.from_cl_array(v)
            self.cl_out |= primary
        if self.meta is None:
            self.meta = _meta_of(v)
        if isinstance(v, DeviceImage):
            self.given.add(id(v))
            if v.dtype == np.float16 and not native:
                self.half |= primary
                w = v.astype(np.float32)
                self.temps.append(w)
                return w
            return v
        if isinstance(v, (np.ndarray, list, tuple)) or hasattr(v, "__array__"):
            try:
                a = np.asarray(v)
            except (ValueError, TypeError):  # a ragged list
                raise UsageError(f"{name} must be an image (an H x W or H x W x C array), "
                                 f"got {type(v).__name__}") from None
            if a.ndim not in (2, 3):
                raise UsageError(f"{name} must be H x W or H x W x C, got shape {a.shape}")
            if a.dtype not in _IMAGE_TYPES:
                hint = "; convert with .astype(np.float32)" if a.dtype.kind in "iub" else ""
                raise UsageError(f"{name} of dtype {a.dtype} is not an image type (uint8, uint16, "
                                 f"float16, float32 or float64){hint}")
            if a.size == 0:
                raise UsageError(f"{name} is empty (shape {a.shape}); give an image with pixels")
            if a.dtype == np.float64:
                return a.astype(np.float32)
            if a.dtype == np.float16 and not native:
                self.half |= primary
                return a.astype(np.float32)
            return v if isinstance(v, np.ndarray) else a  # an Image keeps its .meta
        raise UsageError(f"{name} must be an image (numpy array, DeviceImage or pyopencl array), "
                         f"got {type(v).__name__}")

    def give(self, res: Any) -> Any:
        if isinstance(res, tuple):
            return tuple(self._finish(r) for r in res)
        return self._finish(res)

    def _finish(self, r: Any) -> Any:
        from .io import Image, default_channel_names

        if isinstance(r, DeviceImage):
            if self.half and self.narrow and r.dtype == np.float32:
                h = r.astype(np.float16)
                if id(r) not in self.given and all(r is not t for t in self.temps):
                    self.temps.append(r)  # the float32 result goes back to the pool
                r = h
            if self.meta is not None and id(r) not in self.given:
                r.meta = _adapted(self.meta, r.channels, default_channel_names)
            return r.to_cl_array() if self.cl_out else r
        if isinstance(r, np.ndarray) and r.ndim in (2, 3):
            if self.half and self.narrow and r.dtype == np.float32:
                r = r.astype(np.float16)
            if self.meta is not None:
                n = 1 if r.ndim == 2 else r.shape[2]
                return Image(r, _adapted(self.meta, n, default_channel_names))
        return r

    def release(self) -> None:
        for t in self.temps:
            t.release()
        self.temps.clear()


def _adapted(meta, n: int, defaults):
    """``meta`` for an output of ``n`` channels (its names kept when the count matches)."""
    return meta.with_channels(meta.channels if len(meta.channels) == n else defaults(n))


def effect_call(func: Callable, image_params: tuple[str, ...], reads_half: bool | tuple[str, ...] = False,
                check: Callable | None = None) -> Callable:
    """``func`` called through the shared effect boundary (module docs): metadata passed
    on, half widened and narrowed back unless ``reads_half``, float64 and pyopencl arrays
    taken, empty images refused, and (with ``check(name, value) -> value``, the registry's
    :meth:`~gpgpu_fx.registry.EffectSpec.check_param`) every other parameter checked
    against its annotation: a wrong type is a one-line UsageError naming it. The
    registry wraps every effect with it once."""
    sig = inspect.signature(func)
    skip = set(image_params) | {"device"}

    @functools.wraps(func)
    def call(*args, **kwargs):
        try:
            bound = sig.bind(*args, **kwargs)
        except TypeError:
            return func(*args, **kwargs)  # Python's own message for a wrong call
        if check is not None:
            for name, v in bound.arguments.items():
                if name not in skip and sig.parameters[name].kind not in (
                        inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD):
                    bound.arguments[name] = check(name, v)
        b = _Boundary(reads_half)
        b.narrow = _NARROW.get()
        for name in image_params:
            v = bound.arguments.get(name)
            if v is not None:
                bound.arguments[name] = b.take(v, name)
        try:
            return b.give(func(*bound.args, **bound.kwargs))
        except Exception as exc:
            # kernels enqueued before the failure may still read host memory that
            # unwinding frees (zero-copy inputs): let them finish first
            _settle(bound.arguments)
            if isinstance(exc, OverflowError):  # an integer that does not fit the kernel's type
                raise UsageError(_overflow(func.__name__, bound.arguments, exc)) from None
            raise
        finally:
            b.release()

    call.__gfx_boundary__ = True
    return call


def _settle(arguments: dict) -> None:
    """Wait for the queues an effect call may have used (its images' devices, its
    ``device`` argument, the default device if one exists)."""
    from . import runtime

    devices = {id(d): d for d in [arguments.get("device"), runtime._default]
               if isinstance(d, Device)}
    devices.update({id(v.device): v.device for v in arguments.values() if isinstance(v, DeviceImage)})
    for d in devices.values():
        try:
            d.finish()
        except Exception:  # noqa: BLE001 - the original error is the one to report
            pass


def _overflow(name: str, arguments: dict, exc: OverflowError) -> str:
    """One line naming the integer parameters that are out of range."""
    odd = [f"{k}={v}" for k, v in arguments.items()
           if isinstance(v, (int, np.integer)) and not isinstance(v, bool) and not 0 <= v < 2**31]
    what = (", ".join(odd) + (" is" if len(odd) == 1 else " are")) if odd else "a parameter is"
    return f"{name}: {what} out of range ({exc}); give a value from 0 to 2^31 - 1"
