"""Copies the torch-sys crate and compiles its generated C++ wrapper against another libtorch's
headers; every wrapper function the compiler rejects (an op newer than that libtorch, or one
whose signature changed) gets a body that throws instead, which the wrapper's PROTECT turns
into tch's error. Repeats until the file compiles. Used by scripts/device-build.sh.

Usage: python tools/torch_sys_for.py TORCH_SYS_SRC OUT_DIR LIBTORCH_INCLUDE   (needs c++)
"""

import pathlib
import re
import shutil
import subprocess
import sys

HEADER = re.compile(r"^\w[\w\s*]*\batg_(\w+)\(")
ERROR_LINE = re.compile(r"torch_api_generated\.cpp:(\d+):\d+: error")
PASSES = 5


def disable(lines, error_lines):
    """Replaces the PROTECT body of every function holding one of `error_lines` (1-based)."""
    starts = [i for i, line in enumerate(lines) if HEADER.match(line)]
    names = []
    for function in sorted({max(s for s in starts if s < n) for n in error_lines}, reverse=True):
        name = HEADER.match(lines[function]).group(1)
        body = lines.index("  PROTECT(", function)
        end = lines.index("  )", body)
        lines[body + 1:end] = [f'    throw std::runtime_error("atg_{name} does not exist in this libtorch");']
        names.append(name)
    return names


def main():
    src, dst, include = map(pathlib.Path, sys.argv[1:])
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    cpp = dst / "libtch/torch_api_generated.cpp"
    flags = ["-fsyntax-only", "-std=c++17", "-D_GLIBCXX_USE_CXX11_ABI=1", "-w",
             "-I", str(include), "-I", str(include / "torch/csrc/api/include")]
    disabled = []
    for _ in range(PASSES):
        out = subprocess.run(["c++", *flags, str(cpp)], capture_output=True, text=True)
        if out.returncode == 0:
            print("wrappers made errors:", ", ".join(sorted(disabled)) or "none")
            return
        error_lines = {int(n) for n in ERROR_LINE.findall(out.stderr)}
        if not error_lines:
            sys.exit("the wrapper fails for another reason:\n" + out.stderr[-3000:])
        lines = cpp.read_text().split("\n")
        disabled += disable(lines, error_lines)
        cpp.write_text("\n".join(lines))
    sys.exit(f"the wrapper still fails after {PASSES} passes")


if __name__ == "__main__":
    main()
