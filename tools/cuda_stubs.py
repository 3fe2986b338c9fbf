"""Generate tiny stand-in shared libraries for the CUDA libraries that PyPI's torch links but
a CPU-only run never calls (cuDNN, cuBLAS, NCCL, ...), so `import torch` works without the
~3.5 GB of nvidia-* wheels. Each stub defines, under the right symbol version, every symbol the
torch libraries import from it; a stub function returns 1 (a CUDA-library error status) if it
is ever reached, which only happens on a CUDA code path, and a CPU-only venv never takes one.

Usage: python tools/cuda_stubs.py TORCH_LIB_DIR OUT_DIR   (needs `nm` and `cc` on PATH)
"""

import collections
import pathlib
import re
import subprocess
import sys


# The NVIDIA libraries torch links; the driver (libcuda) is never stubbed so a real one is found.
NVIDIA_PREFIXES = ("libcublas", "libcudnn", "libcufft", "libcufile", "libcurand", "libcusolver",
                   "libcusparse", "libnccl", "libnvrtc", "libnvshmem", "libnvJitLink")


def undefined_symbols(lib: pathlib.Path) -> list[tuple[str, str]]:
    """(symbol, version) pairs imported by `lib`; version is '' when unversioned."""
    out = subprocess.run(
        ["nm", "-D", "--undefined-only", "--with-symbol-versions", str(lib)],
        check=True, capture_output=True, text=True,
    ).stdout
    pairs = []
    for line in out.splitlines():
        name = line.split()[-1]
        sym, _, version = name.partition("@")
        pairs.append((sym, version.lstrip("@")))
    return pairs


def version_files(lib: pathlib.Path) -> dict[str, str]:
    """Symbol version name -> the library file that must define it (ELF version needs)."""
    out = subprocess.run(["readelf", "-V", str(lib)], check=True, capture_output=True, text=True).stdout
    owners, current = {}, None
    for line in out.splitlines():
        if m := re.search(r"File: (\S+)", line):
            current = m.group(1)
        elif (m := re.search(r"Name: (\S+)", line)) and current:
            owners[m.group(1)] = current
    return owners


def unversioned_owner(sym: str, sonames) -> str | None:
    """The missing library whose name stem is the longest prefix of `sym` (cusparseLt before cusparse)."""
    stems = {so.removeprefix("lib").split(".so")[0].lower(): so for so in sonames}
    hits = [stem for stem in stems if sym.lower().startswith(stem)]
    return stems[max(hits, key=len)] if hits else None


def needed(lib: pathlib.Path) -> list[str]:
    out = subprocess.run(["readelf", "-d", str(lib)], check=True, capture_output=True, text=True).stdout
    return [l.split("[", 1)[1].rstrip("]") for l in out.splitlines() if "(NEEDED)" in l]


def main(torch_lib: pathlib.Path, out_dir: pathlib.Path, present: set[str]) -> None:
    libs = sorted(torch_lib.glob("*.so")) + sorted(torch_lib.parent.glob("_C*.so"))
    # soname -> {version -> symbols}
    missing = collections.defaultdict(lambda: collections.defaultdict(set))
    for lib in libs:
        for dep in needed(lib):
            if dep.startswith(NVIDIA_PREFIXES) and dep not in present:
                missing[dep]  # a file to provide even if no versioned symbol names it
        owners = version_files(lib)
        for sym, version in undefined_symbols(lib):
            owner = owners.get(version) if version else unversioned_owner(sym, missing)
            if owner in missing:
                missing[owner][version or owner].add(sym)
    out_dir.mkdir(parents=True, exist_ok=True)
    for soname, versions in sorted(missing.items()):
        src = out_dir / f"{soname}.c"
        script = out_dir / f"{soname}.map"
        syms = sorted(set().union(*versions.values()))
        src.write_text("".join(f"int {s}(void) {{ return 1; }}\n" for s in syms))
        nodes = [f"{v} {{ global: {' '.join(f'{s};' for s in sorted(ss))} }};" for v, ss in sorted(versions.items())]
        script.write_text("\n".join(nodes or [f"{soname} {{ global: *; }};"]) + "\n")
        subprocess.run(
            ["cc", "-shared", "-fPIC", "-O0", "-w", f"-Wl,-soname,{soname}",
             f"-Wl,--version-script,{script}", "-o", str(out_dir / soname), str(src)],
            check=True,
        )
        src.unlink()
        script.unlink()
        print(f"stub {soname}: {len(syms)} symbols")


if __name__ == "__main__":
    lib_dir, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    main(lib_dir, out, {"libcudart.so.13", "libcupti.so.13"})
