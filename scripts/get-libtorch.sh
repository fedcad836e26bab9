#!/usr/bin/env bash
# Puts a CPU libtorch for tch into $1 (default ~/.cache/hsg/libtorch-2.11.0), from PyPI wheels
# (the host of tch's own libtorch zips is not reachable here). ../shared/notes/libtorch.md:
# torch 2.11.0 matches tch 0.24.0; its CUDA-13 libtorch_cpu.so needs libcudart/libcupti .so.13;
# libtorch.so is a shim to the CUDA libraries, replaced by an empty library for a CPU build.
set -euo pipefail
dest=${1:-$HOME/.cache/hsg/libtorch-2.11.0}
[ -f "$dest/.complete" ] && exit 0
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m pip download --quiet --no-deps "torch==2.11.0" "nvidia-cuda-runtime==13.0.96.*" "nvidia-cuda-cupti==13.0.85.*" -d "$work"
mkdir -p "$dest/lib" "$dest/include"
python3 - "$work" "$dest" <<'PY'
import glob, os, shutil, sys, zipfile
work, dest = sys.argv[1], sys.argv[2]
torch = glob.glob(os.path.join(work, "torch-*.whl"))[0]
with zipfile.ZipFile(torch) as z:
    for name in z.namelist():
        if name.startswith("torch/include/"):
            z.extract(name, work)
        elif name in ("torch/lib/libtorch_cpu.so", "torch/lib/libc10.so", "torch/lib/libgomp.so.1") or name.startswith("torch/lib/libgomp"):
            z.extract(name, work)
shutil.copytree(os.path.join(work, "torch/include"), os.path.join(dest, "include"), dirs_exist_ok=True)
for lib in glob.glob(os.path.join(work, "torch/lib/*")):
    shutil.copy(lib, os.path.join(dest, "lib"))
for wheel in glob.glob(os.path.join(work, "nvidia_*.whl")):
    with zipfile.ZipFile(wheel) as z:
        for name in z.namelist():
            base = os.path.basename(name)
            if base.startswith(("libcudart.so.13", "libcupti.so.13")):
                with z.open(name) as src, open(os.path.join(dest, "lib", base), "wb") as out:
                    shutil.copyfileobj(src, out)
PY
gcc -shared -x c /dev/null -o "$dest/lib/libtorch.so"
touch "$dest/.complete"
echo "libtorch in $dest"
