"""The gRPC stubs of sightline.v1, generated from proto/sightline/v1/*.proto.

Generated code is never committed. It is made with Debian's protobuf compiler (``protoc``, from
``protobuf-compiler``) and gRPC Python plugin (``grpc_python_plugin``, from
``protobuf-compiler-grpc``) into a directory of your choice:

    /usr/bin/python3 -m sightline.stubs OUT_DIR [--proto-root DIR]

which writes ``OUT_DIR/sightline/v1/*_pb2.py`` and ``*_pb2_grpc.py``. The generated modules import
each other as ``sightline.v1.*``, so :func:`load` adds ``OUT_DIR/sightline`` to this package's
search path and ``sightline.v1`` resolves to them.

:func:`load` finds the stubs, in this order: already importable; ``$SIGHTLINE_STUBS`` (an
OUT_DIR as above); generated on first use from the ``proto/`` folder of the repository this
package sits in, into ``${XDG_CACHE_HOME:-~/.cache}/sightline/python-stubs/<hash of the .proto
files>``.
"""

import argparse
import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace

PROTOS = ("types", "sessions", "ingest", "maps", "poses")
_PACKAGE_DIR = Path(__file__).resolve().parent
# clients/python/sightline -> the repository root.
_REPO_PROTO_ROOT = _PACKAGE_DIR.parent.parent.parent / "proto"

_loaded = None


class StubsError(ImportError):
    """The stubs could not be found or generated."""


def _tool(name, package):
    path = shutil.which(name) or (f"/usr/bin/{name}" if os.access(f"/usr/bin/{name}", os.X_OK)
                                  else None)
    if not path:
        raise StubsError(f"{name} not found: install Debian's {package} "
                         f"(apt-get install {package})")
    return path


def generate(out_dir, proto_root=None):
    """Generates the sightline.v1 stubs into ``out_dir``; returns ``out_dir`` as a Path."""
    proto_root = Path(proto_root) if proto_root else _REPO_PROTO_ROOT
    sources = [proto_root / "sightline" / "v1" / f"{p}.proto" for p in PROTOS]
    missing = [str(s) for s in sources if not s.is_file()]
    if missing:
        raise StubsError(f"no .proto files at {', '.join(missing)} (pass --proto-root)")
    protoc = _tool("protoc", "protobuf-compiler")
    plugin = _tool("grpc_python_plugin", "protobuf-compiler-grpc")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    command = [protoc, f"-I{proto_root}", f"--python_out={out_dir}",
               f"--grpc_python_out={out_dir}", f"--plugin=protoc-gen-grpc_python={plugin}",
               *map(str, sources)]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise StubsError(f"protoc failed ({result.returncode}): {result.stderr.strip()}")
    return out_dir


def _cache_dir(proto_root):
    digest = hashlib.sha256()
    for p in PROTOS:
        digest.update((proto_root / "sightline" / "v1" / f"{p}.proto").read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "sightline" / "python-stubs" / digest.hexdigest()[:16]


def _generate_cached(proto_root):
    target = _cache_dir(proto_root)
    if (target / "sightline" / "v1" / "poses_pb2_grpc.py").is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=".tmp-", dir=target.parent))
    try:
        generate(scratch, proto_root)
        try:
            scratch.rename(target)  # atomic; another process may have won the race
        except OSError:
            if not (target / "sightline" / "v1" / "poses_pb2_grpc.py").is_file():
                raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return target


def _add_to_package_path(out_dir):
    import sightline
    entry = str(Path(out_dir).resolve() / "sightline")
    if not (Path(entry) / "v1" / "poses_pb2_grpc.py").is_file():
        raise StubsError(f"no generated stubs in {out_dir} (expected {entry}/v1/*_pb2.py; "
                         f"run /usr/bin/python3 -m sightline.stubs {out_dir})")
    if entry not in sightline.__path__:
        sightline.__path__.append(entry)
    importlib.invalidate_caches()


def _import_all():
    modules = {}
    for p in PROTOS:
        modules[f"{p}_pb2"] = importlib.import_module(f"sightline.v1.{p}_pb2")
        if p != "types":
            modules[f"{p}_pb2_grpc"] = importlib.import_module(f"sightline.v1.{p}_pb2_grpc")
    return SimpleNamespace(**modules)


def load():
    """Returns a namespace of the generated modules (``types_pb2``, ``maps_pb2_grpc``, ...)."""
    global _loaded
    if _loaded is not None:
        return _loaded
    try:
        _loaded = _import_all()
        return _loaded
    except ImportError:
        pass
    if os.environ.get("SIGHTLINE_STUBS"):
        _add_to_package_path(os.environ["SIGHTLINE_STUBS"])
    elif (_REPO_PROTO_ROOT / "sightline" / "v1" / "types.proto").is_file():
        _add_to_package_path(_generate_cached(_REPO_PROTO_ROOT))
    else:
        raise StubsError("the sightline.v1 stubs are not generated: run "
                         "/usr/bin/python3 -m sightline.stubs OUT_DIR --proto-root PROTO_DIR "
                         "and set SIGHTLINE_STUBS=OUT_DIR")
    _loaded = _import_all()
    return _loaded


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python3 -m sightline.stubs",
        description="Generate the sightline.v1 Python stubs with protoc and grpc_python_plugin.")
    parser.add_argument("out_dir", help="where to write sightline/v1/*_pb2*.py")
    parser.add_argument("--proto-root", default=None,
                        help=f"the folder holding sightline/v1/*.proto (default {_REPO_PROTO_ROOT})")
    args = parser.parse_args(argv)
    try:
        out = generate(args.out_dir, args.proto_root)
    except StubsError as e:
        print(f"sightline.stubs: {e}", file=sys.stderr)
        return 1
    print(f"wrote the sightline.v1 stubs to {out}/sightline/v1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
