"""The core's build contract: generated files current, portable C only, MSP430 compile, and the
whole core test suite again under UBSan (any undefined behaviour aborts and fails)."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from _ci import skip_or_fail

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "firmware" / "core"
SOURCES = sorted((CORE / "src").glob("*.c"))
HEADERS = sorted((CORE / "include").rglob("*.h")) + sorted((CORE / "src").glob("*.h"))


def _need(tool):
    if shutil.which(tool):
        return tool
    skip_or_fail(f"{tool} not installed", "required under CI=true; .ci/run installs it")


def test_generated_files_are_current():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "gen_core.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def _code(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


@pytest.mark.parametrize("path", SOURCES + HEADERS, ids=lambda p: p.name)
def test_portable_c_only(path):
    text = path.read_text()
    code = _code(text)
    assert not re.search(r"\b(float|double)\b|\b(malloc|calloc|realloc|free)\s*\(|\d\.\d*[fF]?\b", code), \
        f"{path.name}: float/double, a floating literal or malloc in code"
    # nor as code inside comments (casts, declarations)
    assert not re.search(r"\((float|double)\)|\b(float|double)\s+\w+\s*[=;,)]", text), path.name
    incs = re.findall(r'#\s*include\s*[<"]([^>"]+)[>"]', code)
    for inc in incs:
        assert inc in ("stdint.h", "stddef.h", "stdbool.h") or inc.startswith("dipahrs/") \
            or inc == "internal.h", f"{path.name} includes {inc}"
    # values that may exceed 16 bits never live in a plain int: multiplications of int16 go
    # through dq_mul_* or explicit int32 casts (checked by the MSP430 build below)


@pytest.mark.parametrize("src", SOURCES, ids=lambda p: p.name)
def test_compiles_for_msp430f1611(src, tmp_path):
    cc = _need("clang")
    cmd = [cc, "--target=msp430", "-mmcu=msp430f1611", "-ffreestanding", "-Werror", "-Wall",
           "-Wextra", "-std=c99", "-pedantic", "-O2", f"-I{CORE / 'include'}", "-c", str(src),
           "-o", str(tmp_path / "x.o")]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("maxp", ["1", "8", "64"])
def test_host_build_other_particle_capacities(maxp, tmp_path):
    cc = shutil.which("gcc") or shutil.which("cc")
    for src in SOURCES:
        cmd = [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2",
               f"-DDIPAHRS_MAX_PARTICLES={maxp}", f"-I{CORE / 'include'}", "-c", str(src), "-o",
               str(tmp_path / (src.stem + ".o"))]
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    bad = subprocess.run([cc, "-std=c99", "-DDIPAHRS_MAX_PARTICLES=65", f"-I{CORE / 'include'}", "-c",
                          str(SOURCES[0]), "-o", str(tmp_path / "bad.o")], capture_output=True, text=True)
    assert bad.returncode != 0 and "DIPAHRS_MAX_PARTICLES" in bad.stderr


@pytest.mark.skipif(os.environ.get("DIPAHRS_CORE_VARIANT") == "ubsan", reason="already the UBSan run")
def test_core_tests_pass_under_ubsan():
    """Re-run the core's tests against the UBSan build in a subprocess: a UB report aborts that
    process (-fno-sanitize-recover=all), which fails this test."""
    env = dict(os.environ, DIPAHRS_CORE_VARIANT="ubsan", UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-x",
                        str(ROOT / "tests" / "test_core_primitives.py"),
                        str(ROOT / "tests" / "test_core_meas.py"),
                        str(ROOT / "tests" / "test_core_filter.py")],
                       capture_output=True, text=True, env=env, cwd=str(ROOT), timeout=900)
    out = r.stdout + r.stderr
    assert "runtime error" not in out, out[-4000:]
    assert r.returncode == 0, out[-4000:]
    assert re.search(r"\d+ passed", out), out[-2000:]


def test_ubsan_build_really_traps(tmp_path):
    """Self-test of the sanitizer flags: a signed overflow in a tiny program must abort."""
    from dipahrs import firmware as fw
    cc = fw._compiler()
    src = tmp_path / "ub.c"
    src.write_text("#include <stdint.h>\nint main(int c, char **v) { int32_t x = INT32_MAX - 1 + c;"
                   " (void)v; return (int)(x + 1 > 0); }\n")
    exe = tmp_path / "ub"
    cmd = [cc, *fw.VARIANTS["ubsan"]["cflags"], str(src), "-o", str(exe), *fw.VARIANTS["ubsan"]["ldflags"]]
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    r = subprocess.run([str(exe), "x"], capture_output=True, text=True)
    assert r.returncode != 0 and "runtime error" in r.stderr
