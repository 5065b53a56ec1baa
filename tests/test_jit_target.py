"""vbi.jit_target: the CPU model numba tunes vbi's kernels for.

Each case imports vbi in a fresh process whose host CPU name is patched (numba's
configuration is process-wide and read once its code generator exists):
- on a host named in RETUNE, ``import vbi`` sets numba's CPU_NAME to RETUNE's model (the
  features stay the host's), and the code generator numba then builds reports that model
  in its cache key (``magic_tuple``);
- numba's own switches (NUMBA_CPU_NAME, NUMBA_CPU_FEATURES) and VBI_CPU_TUNING=native keep
  numba's choice, as does a host not in RETUNE; another value of VBI_CPU_TUNING warns,
  naming it, and tunes as the default;
- a process that compiled with numba before importing vbi keeps the host's model: changing
  it then would mislabel numba's cache.
- with VBI_SLOW=1: the same batches (smooth with TMDs, rough as lanes and generic, fuzzy, a
  half car on a rough road) under numba's native model and under RETUNE's give
  bit-identical peaks and final states, each compiled into a cache of its own.
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest

from vbi import jit_target

HOST = "znver5"
PROBE = textwrap.dedent("""
    import json, sys
    from llvmlite import binding
    binding.get_host_cpu_name = lambda: {host!r}
    if {compile_first}:
        import numba
        numba.njit(lambda: 1)()
    import vbi  # noqa: F401
    from numba.core import config, registry
    codegen = registry.cpu_target.target_context.codegen()
    print(json.dumps([config.CPU_NAME, codegen.magic_tuple()[1]]))
""")


def probe(host: str = HOST, compile_first: bool = False, **env: str) -> list:
    """[numba's CPU_NAME, the CPU of its cache key] after ``import vbi`` in a fresh process."""
    environ = {k: v for k, v in os.environ.items()
               if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", jit_target.SWITCH)}
    out = subprocess.run([sys.executable, "-c", PROBE.format(host=host,
                                                             compile_first=compile_first)],
                         env={**environ, **env}, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_host_in_the_table_is_tuned_for_its_replacement():
    tuned = jit_target.RETUNE[HOST]
    assert tuned != HOST
    assert probe() == [tuned, tuned]


@pytest.mark.parametrize("env", [{"NUMBA_CPU_NAME": "haswell"},
                                 {"NUMBA_CPU_FEATURES": "+avx,+avx2"},
                                 {jit_target.SWITCH: "native"},
                                 {jit_target.SWITCH: " Native "}])
def test_the_environment_keeps_numbas_choice(env):
    name, key = probe(**env)
    assert name == env.get("NUMBA_CPU_NAME")  # numba's own value: None unless set
    assert key == env.get("NUMBA_CPU_NAME", HOST)


def test_an_unknown_switch_value_warns_and_tunes_as_auto():
    environ = {k: v for k, v in os.environ.items()
               if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    out = subprocess.run([sys.executable, "-W", "always", "-c", PROBE.format(
        host=HOST, compile_first=False)], env={**environ, jit_target.SWITCH: "fast"},
        capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1])[0] == jit_target.RETUNE[HOST]
    assert f"{jit_target.SWITCH}='fast' is not understood" in out.stderr


def test_a_host_not_in_the_table_is_left_alone():
    assert "skylake" not in jit_target.RETUNE
    assert probe(host="skylake") == [None, "skylake"]


def test_a_process_that_compiled_first_keeps_the_host_model():
    assert probe(compile_first=True) == [None, HOST]


BATCHES = textwrap.dedent("""
    import sys
    import numpy as np
    import yaml
    sys.path.insert(0, {benchmarks!r})
    from bench_lanes import batch
    from vbi.config import scenario_from_config
    from vbi.engine import run_batch
    half = yaml.safe_load(open({half_car!r}))
    speeds = np.linspace(20.0, 100.0, 3)
    cases = {{
        "smooth": batch(np.linspace(10.0, 200.0, 12), 1, road=False),
        "lanes": batch(speeds, 16),
        "generic": batch(speeds, 2),
        "fuzzy": [scenario_from_config({{"vehicle": {{"speed": v}},
                                         "controller": {{"kind": "fuzzy"}}}}) for v in (20.0, 90.0)],
        "half_car": [scenario_from_config({{"vehicle": {{**half, "speed": 40.0}},
                                            "road": {{"kind": "iso8608", "class": "C", "seed": 3}}}})],
    }}
    out = {{}}
    for name, scenarios in cases.items():
        for window in ("run", "crossing"):
            result = run_batch(scenarios, vehicle_window=window)
            for key, value in result.peaks.items():
                out[f"{{name}}/{{window}}/{{key}}"] = np.asarray(value)
            out[f"{{name}}/{{window}}/final"] = np.asarray(result.final_state)
    np.savez(sys.argv[1], **out)
""")


@pytest.mark.skipif(not os.environ.get("VBI_SLOW"),
                    reason="compiles every kernel twice (minutes): set VBI_SLOW=1")
def test_the_retuned_code_computes_the_same_bits(tmp_path):
    import numpy as np

    import vbi

    root = os.path.dirname(os.path.dirname(os.path.abspath(vbi.__file__)))
    script = tmp_path / "batches.py"
    script.write_text(BATCHES.format(benchmarks=os.path.join(root, "benchmarks"),
                                     half_car=os.path.join(root, "vbi", "conf", "vehicle",
                                                           "half_car.yaml")))
    from llvmlite import binding

    features = binding.get_host_cpu_features().flatten()
    results = {}
    for name, cpu in (("native", None), ("retuned", jit_target.RETUNE[HOST])):
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_NAME"}
        env.update(NUMBA_CACHE_DIR=str(tmp_path / name / "numba"),
                   VBI_CACHE_DIR=str(tmp_path / name / "vbi"), NUMBA_CPU_FEATURES=features)
        if cpu is None:
            env[jit_target.SWITCH] = "native"
        else:
            env["NUMBA_CPU_NAME"] = cpu
        subprocess.run([sys.executable, str(script), str(tmp_path / f"{name}.npz")], env=env,
                       check=True, cwd=root)
        results[name] = np.load(tmp_path / f"{name}.npz")
    native, retuned = results["native"], results["retuned"]
    assert sorted(native.files) == sorted(retuned.files) and len(native.files) > 50
    for key in native.files:
        assert np.array_equal(native[key], retuned[key], equal_nan=True), key
