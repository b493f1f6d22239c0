"""The adapter's ``--ros-args`` parameter parsing against real rclpy (Jazzy, rcl_yaml_param_parser).

For each case (an argument vector, params files written to a temporary directory, and a few
nodes), real rclpy is run in a subprocess (``SPLINE_STACK_BACKEND`` unset, one ``Context`` per
case, ``node._parameter_overrides`` of each node) and the adapter's parser is called directly
(:func:`parse_ros_args` and :func:`overrides_for_node`, no DDS).  Both must accept or both
reject a case; when accepted, every node must get the same names with the same types and
values (doubles compared bit for bit, NaN equal to NaN).

Cases are hand-picked edge cases (scalar typing, lists, rule syntax, node prefixes, params-file
structure, node keys, precedence) and seeded random ones (argument vectors mixing ``-p`` rules
and generated params files).  The C number parsing that rcl relies on (``strtoll``,
``strtod``) is also compared with the C library itself.
"""

from __future__ import annotations

import ctypes
import inspect
import json
import math
import os
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rclpy")

from spline_msgs_py.runtime import arguments  # noqa: E402
from spline_msgs_py.runtime.errors import ArgumentError, ParamsFileError  # noqa: E402

NODES = [("n", ""), ("n", "/sim"), ("m", ""), ("n", "/sim/deep")]


def _enc(v: Any) -> Any:
    """A parameter value as JSON that keeps its type and every bit of a double."""
    if isinstance(v, bool):
        return ["b", v]
    if isinstance(v, int):
        return ["i", v]
    if isinstance(v, float):
        return ["f", v.hex()]
    if isinstance(v, str):
        return ["s", v]
    if v is None:
        return None
    return [_enc(x) for x in v]


# the rclpy process encodes the values with the same _enc (its source is prepended)
_RCLPY_SIDE = "from typing import Any\n\n\n" + inspect.getsource(_enc) + r"""
import json, sys
import rclpy
from rclpy.context import Context
from rclpy.node import Node


def libyaml_version():
    import ctypes
    with open("/proc/self/maps") as maps:
        paths = {line.split()[-1] for line in maps if "libyaml" in line and "/" in line}
    for path in sorted(paths):
        if "yaml_param_parser" in path or "rcl" in path or len(paths) == 1:
            lib = ctypes.CDLL(path)
            lib.yaml_get_version_string.restype = ctypes.c_char_p
            return lib.yaml_get_version_string().decode()
    return None


reported = False
for line in sys.stdin:
    case = json.loads(line)
    ctx = Context()
    try:
        rclpy.init(args=["prog", "--ros-args", *case["argv"]], context=ctx)
    except Exception as exc:
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}), flush=True)
        continue
    if not reported:
        print(json.dumps({"libyaml": libyaml_version()}), flush=True)
        reported = True
    try:
        out = []
        for name, ns in case["nodes"]:
            node = Node(name, namespace=ns, context=ctx)
            out.append({k: [p.type_.name, _enc(p.value)] for k, p in node._parameter_overrides.items()})
            node.destroy_node()
        print(json.dumps({"nodes": out}), flush=True)
    except Exception as exc:
        print(json.dumps({"error": f"node: {type(exc).__name__}: {exc}"}), flush=True)
    finally:
        ctx.try_shutdown()
"""


def _adapter(case: dict[str, Any]) -> dict[str, Any]:
    try:
        ra = arguments.parse_ros_args(["prog", "--ros-args", *case["argv"]])
    except (ArgumentError, ParamsFileError) as exc:
        return {"error": str(exc)}
    out = []
    for name, ns in case["nodes"]:
        name, ns = ra.node_name or name, ra.namespace or ns  # -r __node:= / __ns:= (as the adapter's Node)
        fqn = ns.rstrip("/") + "/" + name
        out.append({k: [e.type_.name, _enc(e.value)] for k, e in arguments.overrides_for_node(ra, fqn).items()})
    return {"nodes": out}


def _run_rclpy(cases: list[dict[str, Any]]) -> list[dict[str, Any]]:
    env = {k: v for k, v in os.environ.items() if k not in ("SPLINE_STACK_BACKEND", "CYCLONEDDS_URI")}
    env.update(ROS_DOMAIN_ID=str(random.Random(os.getpid()).randint(150, 229)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="OFF", PYTHONUNBUFFERED="1")
    r = subprocess.run([sys.executable, "-c", _RCLPY_SIDE], input="".join(json.dumps(c) + "\n" for c in cases),
                       capture_output=True, text=True, env=env, timeout=900)
    lines = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    version = [line["libyaml"] for line in lines if "libyaml" in line]
    lines = [line for line in lines if "libyaml" not in line]
    assert r.returncode == 0 and len(lines) == len(cases), (r.returncode, len(lines), r.stderr[-3000:])
    return lines, (version[0] if version else None)


def _libyaml_at_least(version: str | None, wanted: tuple[int, ...]) -> bool:
    try:
        return tuple(int(x) for x in (version or "").split(".")[:3]) >= wanted
    except ValueError:
        return False


def _differences(cases: list[dict[str, Any]], results: list[dict[str, Any]]) -> list[str]:
    diffs = []
    for case, want in zip(cases, results):
        if case["id"] in _LIBYAML_DEPENDENT:
            continue  # compared in test_colons_in_flow_collections_follow_libyaml_0_2
        got = _adapter(case)
        if ("error" in want) != ("error" in got) or want.get("nodes") != got.get("nodes"):
            diffs.append(f"{case['id']}: argv={case['argv']}\n    rclpy:   {want}\n    adapter: {got}")
    return diffs


# ============================================================================ hand-picked cases
_VALUES = [
    # booleans exactly as rcl spells them; other spellings are strings
    "y", "Y", "n", "N", "yes", "Yes", "YES", "yEs", "no", "No", "NO", "true", "True", "TRUE", "tRue",
    "false", "False", "FALSE", "on", "On", "ON", "oN", "off", "Off", "OFF",
    # doubles: YAML specials, C strtod forms (inf/nan words, hex floats), range limits
    "inf", "-inf", "+inf", "INF", "Infinity", "-infinity", "infinit", ".inf", "-.inf", "+.inf", ".Inf", ".INF",
    "-.INF", "nan", "NaN", "-nan", "nan(123)", ".nan", ".NaN", ".NAN", "-.nan", "+.nan", "1e3", "1E3", "-2E+4",
    "1e", "1.", ".5", "5.e1", "-0.0", "0x1.8p1", "0x.8", "0X1P3", "1e999", "-1e999", "1e-400", "4e-320",
    "5e-324", "0x1p-1074", "0x1p-1075", "2.2250738585072014e-308", "1.7976931348623157e308", "08", "09.5",
    # integers: C strtoll base 0 (hex, octal), int64 range, YAML 1.1/1.2 forms that are strings in rcl
    "0", "-0", "+5", "42", "0x1F", "0X1f", "010", "0777", "0x", "0x1g", "0b101", "0o7", "1_000", "1,000",
    "9223372036854775807", "9223372036854775808", "-9223372036854775808", "-9223372036854775809",
    # strings
    "null", "Null", "~", "abc", "a b", "5 6", "abc:def", "a:=b", "+", ".", "..", "1..2", "é",
    "'5'", '"5"', "'yes'", '"nan"', "''", '""', '"\\t"', "!!str 5", "!!str true", "!!int abc", "!!float 1",
    "&x 5", "|\n 5", "|\n 5\n", "- 1\n- 2", "1\n---\n2",
    # lists: one type, mixed (error), empty (NOT_SET), nested (rcl keeps the last list)
    "[1, 2]", "[1.0, 2.5]", "[1, 2.5]", "[2.5, 1]", "[true, 1]", "[y, n, on]", "[a, 1]", "[1, a]", "[a, 'b']",
    "['1', 2]", "[]", "[~]", "[1,]", "[,]", "[.inf, -.inf, .nan]", "[1, 0x10, 010]", "[[1], 2]", "[1, [2]]",
    "[[1, 2], [3]]", "[[], 1]",
    # rejected: mapping, alias, invalid YAML, unquoted empty, blank (NOT_SET)
    "{a: 1}", "*x", "[1,2", "'a'b", "-", "", " ", "#c",
    # ':' and '?' inside a plain scalar in a flow collection: libyaml >= 0.2.1 / 0.2.5 reads them
    "[x:y]", "[a, b:c]", "[a?b]",
]
_NAMES = [
    "a.b", "a..b", "a.", ".a", "_a", "__a", "a__b", "a___node", "a/b", "/a", "1a", "a1", "a-b", "rostopic",
    "rostopic:x", "n:a", "m:a", "/n:a", "n:n:a", "*:a", "**:a", "__node", "__ns", "a.*", "~a", "a b", "a:b",
    "", "é", "n:a.b", "sim:a", "n:1a",
]
_FILES = {
    "wild_node": "/**:\n  ros__parameters:\n    a: 1\n    b: 1\nn:\n  ros__parameters:\n    a: 2\n",
    "node_wild": "n:\n  ros__parameters:\n    a: 2\n/**:\n  ros__parameters:\n    a: 1\n    b: 1\n",
    "slash_n": "/n:\n  ros__parameters:\n    a: 3\n",
    "nested_ns": "sim:\n  n:\n    ros__parameters:\n      a: 4\n      g: {kp: 1, ki: [1, 2]}\n",
    "nested_params": ("n:\n  ros__parameters:\n    gains:\n      kp: 1.5\n      inner:\n        x: y\n"
                      "    after: 2\n"),
    "dotted_nested": "n:\n  ros__parameters:\n    a:\n      b.c:\n        d: 1\n      e: 2\n",
    "key_prefix": "n:\n  ros__parametersXYZ:\n    a: 5\n",
    "empty": "",
    "scalar": "hello\n",
    "top_list": "- a\n",
    "no_ros_parameters": "n:\n  parameters:\n    a: 1\n",
    "no_value": "n:\n  ros__parameters:\n    a:\n",
    "empty_list": "n:\n  ros__parameters:\n    a: []\n",
    "mixed_list": "n:\n  ros__parameters:\n    a: [1, 2.5]\n",
    "block_list": "n:\n  ros__parameters:\n    a:\n      - 1.5\n      - .inf\n",
    "bad_node_name": "n-x:\n  ros__parameters:\n    a: 1\n",
    "keys": ("/sim/*:\n  ros__parameters:\n    a: 6\n/*:\n  ros__parameters:\n    b: 6\n"
             "/**/n:\n  ros__parameters:\n    c: 6\nsim/n:\n  ros__parameters:\n    d: 6\n"
             "/sim/**:\n  ros__parameters:\n    e: 6\n"),
    "duplicates": "n:\n  ros__parameters:\n    a: 1\n    a: x\nn:\n  ros__parameters:\n    a: 2.5\n",
    "alias": "n:\n  ros__parameters:\n    a: &x 1\n    b: *x\n",
    "extra_key": "n:\n  ros__parameters:\n    a: 1\n  other: 2\n",
    "scalar_params": "n:\n  ros__parameters: 5\n",
    "empty_params": "n:\n  ros__parameters: {}\n",
    "two_documents": "n:\n  ros__parameters:\n    a: 1\n---\nn:\n  ros__parameters:\n    b: 2\n",
    "odd_keys": "n:\n  ros__parameters:\n    1: a\n    true: b\n    'my-p': c\n    x y: d\n",
    "list_of_maps": "n:\n  ros__parameters:\n    a: [{x: 1}]\n",
    "nested_lists": "n:\n  ros__parameters:\n    a: [[1], [2, 3]]\n",
    "star_keys": "'*':\n  ros__parameters:\n    a: 7\n'**':\n  ros__parameters:\n    b: 7\n",
    "trailing_slash": "ns/:\n  ros__parameters:\n    a: 1\n",
    "double_slash": "//n:\n  ros__parameters:\n    a: 1\n",
    "digit_namespace": "/1sim/n:\n  ros__parameters:\n    a: 1\n",
    "quoted_values": "n:\n  ros__parameters:\n    a: 'yes'\n    b: \"1\"\n    c: !!str 0x10\n    d: y\n    e: 010\n",
    "typed_again": "n:\n  ros__parameters:\n    a: x\n    a: 1.5\n    b: 1.5\n    b: x\n",
    "empty_key": "n:\n  ros__parameters:\n    '': 1\n",
    "not_yaml": "n:\n  ros__parameters:\n    a: [1, 2\n",
    "wild_plain": "/**:\n  ros__parameters:\n    a: 10\n",
    "flow_colon": "n:\n  ros__parameters:\n    a: [http://x, b]\n",
}
# cases whose outcome depends on the libyaml version rcl was built with (the PyPI rcl wheel
# bundles libyaml 0.1.7; a ROS 2 Jazzy install has libyaml_vendor's 0.2.5, as PyYAML has)
_LIBYAML_DEPENDENT = {"value '[x:y]'", "value '[a, b:c]'", "value '[a?b]'", "file flow_colon"}
_PRECEDENCE = [
    # within one section a later value wins; across sections the later-created section wins
    ["-p", "a:=9", "--params-file", "{wild_node}"],
    ["--params-file", "{wild_node}", "-p", "a:=9"],
    ["--params-file", "{wild_node}", "-p", "b:=9"],
    ["-p", "b:=9", "--params-file", "{wild_node}"],
    ["-p", "n:a:=1", "-p", "a:=2"],
    ["-p", "a:=2", "-p", "n:a:=1"],
    ["-p", "a:=2", "-p", "n:a:=1", "-p", "a:=3"],
    ["-p", "n:a:=1", "--params-file", "{slash_n}"],
    ["--params-file", "{slash_n}", "-p", "n:a:=1"],
    ["--params-file", "{node_wild}", "-p", "n:a:=8"],
    ["--params-file", "{wild_plain}", "--params-file", "{wild_node}"],
    ["--params-file", "{wild_node}", "--params-file", "{wild_plain}"],
    ["--params-file", "{wild_node}", "--params-file", "{wild_node}"],
    # rcl keeps one value per type: a later value of a later-ranked type does not replace
    ["-p", "a:=true", "-p", "a:=5"], ["-p", "a:=5", "-p", "a:=true"], ["-p", "a:=[1]", "-p", "a:=5"],
    ["-p", "a:=5", "-p", "a:=[1]"], ["-p", "a:=x", "-p", "a:=1.5"], ["-p", "a:=1.5", "-p", "a:=x"],
    ["-p", "a:=1", "-p", "a:=[]"], ["-p", "a:=[1, 2]", "-p", "a:=[3]"], ["-p", "a:=[a]", "-p", "a:=[1.5]"],
    # other flags around the rules; malformed structure
    ["-p", "a:=1", "--", "-p", "b:=2"], ["--param", "a:=1"], ["-p"], ["-p", "a"], ["-p", "a:"], ["-p", "a=1"],
    ["--params-file"], ["--params-file", "/nonexistent/params.yaml"], ["--frobnicate"],
    ["-r", "__node:=other", "-p", "n:a:=1"],
]


def _hand_picked() -> list[tuple[str, list[str]]]:
    cases = [(f"value {v!r}", ["-p", f"a:={v}"]) for v in _VALUES]
    cases += [(f"name {n!r}", ["-p", f"{n}:=1"]) for n in _NAMES]
    cases += [(f"file {k}", ["--params-file", "{%s}" % k]) for k in _FILES]
    cases += [(f"order {' '.join(a)}", a) for a in _PRECEDENCE]
    return cases


# ============================================================================ generated cases
_ATOMS = {
    "bool": ["y", "n", "Y", "N", "yes", "No", "ON", "off", "true", "False", "TRUE"],
    "int": ["0", "1", "-1", "+5", "42", "010", "0x1F", "9223372036854775807", "-7"],
    "double": ["1e3", "1.", ".5", "-2.5e-3", "08", "inf", "-inf", ".inf", "-.Inf", ".nan", "NaN",
               "Infinity", "0x1p-3", "9223372036854775808", "1.5"],
    "string": ["abc", "null", "~", "1_000", "0x", "1e", "tRue", "-.nan", "1e999", "4e-320", "'5'",
               '"true"', "!!str 1", "a b", "x:y", "é"],
}
_NUMERIC_CHARS = "0123456789" * 3 + "+-.eExXpP_ainfINF"
_KEYS = ["/**", "n", "/n", "m", "/*", "*", "**", "/sim/n", "sim/n", "/sim/*", "/**/n", "/sim/**", "/sim/deep/n",
         "/**/deep/*"]
_BAD_KEYS = ["n-x", "//n", "1n", "/sim/"]
_PARAM_NAMES = ["a", "b", "g.kp", "_x", "x1"]  # not use_sim_time: rclpy's Node declares it itself


def _gen_scalar(rng: random.Random, kind: str | None = None) -> str:
    if kind is None and rng.random() < 0.25:
        return "".join(rng.choice(_NUMERIC_CHARS) for _ in range(rng.randint(1, 6)))
    return rng.choice(_ATOMS[kind or rng.choice(list(_ATOMS))])


def _gen_value(rng: random.Random) -> str:
    r = rng.random()
    if r < 0.55:
        return _gen_scalar(rng)
    if r < 0.9:
        kind = rng.choice(list(_ATOMS)) if rng.random() < 0.7 else None
        items = [_gen_scalar(rng, kind) for _ in range(rng.randint(0, 4))]
        items = [a for a in items if ":" not in a and "?" not in a]  # libyaml-version dependent in lists
        return "[" + ", ".join(items) + "]"
    return rng.choice(["[[1], 2]", "[1, [2, 3]]", "{a: 1}", "", "[]", "[1, 2.5]", "'x'", "*a"])


def _gen_file(rng: random.Random) -> str:
    lines = []
    for _ in range(rng.randint(1, 3)):
        key = rng.choice(_BAD_KEYS) if rng.random() < 0.05 else rng.choice(_KEYS)
        indent = "  "
        if rng.random() < 0.15 and "/" in key.strip("/") and "*" not in key:
            ns, node = key.strip("/").rsplit("/", 1)
            lines += [f"{ns}:", f"  {node}:"]
            indent = "    "
        else:
            lines.append(f"'{key}':" if key.startswith("*") else f"{key}:")
        lines.append(f"{indent}ros__parameters:")
        for _ in range(rng.randint(1, 3)):
            name = rng.choice(_PARAM_NAMES)
            value = _gen_value(rng)
            if value in ("", "*a") and rng.random() < 0.7:
                value = "1"
            if rng.random() < 0.15:
                lines += [f"{indent}  group:", f"{indent}    {name}: {value}"]
            else:
                lines.append(f"{indent}  {name}: {value}")
    return "\n".join(lines) + "\n"


def _gen_rule(rng: random.Random) -> str:
    prefix = rng.choice(["", "", "", "n:", "m:", "sim:"])
    name = rng.choice(_PARAM_NAMES) if rng.random() < 0.93 else rng.choice(["1a", "a..b", "__a", "a-b", "a.*"])
    return f"{prefix}{name}:={_gen_value(rng)}"


def _generated(seed: int, count: int) -> tuple[dict[str, str], list[tuple[str, list[str]]]]:
    rng = random.Random(seed)
    files: dict[str, str] = {}
    cases = []
    for k in range(count):
        argv: list[str] = []
        for _ in range(rng.randint(1, 4)):
            if rng.random() < 0.35:
                fname = f"gen{k}_{len(files)}"
                files[fname] = _gen_file(rng)
                argv += ["--params-file", "{%s}" % fname]
            else:
                argv += ["-p", _gen_rule(rng)]
        cases.append((f"generated {k}", argv))
    return files, cases


# ============================================================================ the comparison
def _materialise(named: list[tuple[str, list[str]]], paths: dict[str, str]) -> list[dict[str, Any]]:
    return [{"id": cid, "argv": [a.format(**paths) if a.startswith("{") else a for a in argv],
             "nodes": [list(n) for n in NODES]} for cid, argv in named]


@pytest.fixture(scope="module")
def parity(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Every case (hand-picked and generated) run once through rclpy, in one subprocess."""
    d = tmp_path_factory.mktemp("params")
    gen_files, gen_cases = _generated(seed=20240613, count=260)
    paths = {}
    for name, text in {**_FILES, **gen_files}.items():
        (d / f"{name}.yaml").write_text(text, encoding="utf-8")
        paths[name] = str(d / f"{name}.yaml")
    hand = _materialise(_hand_picked(), paths)
    gen = _materialise(gen_cases, paths)
    results, libyaml = _run_rclpy(hand + gen)
    return {"hand": (hand, results[:len(hand)]), "generated": (gen, results[len(hand):]), "paths": paths,
            "libyaml": libyaml}


def test_hand_picked_edge_cases_give_the_overrides_rclpy_gives(parity):
    cases, results = parity["hand"]
    diffs = _differences(cases, results)
    assert not diffs, f"{len(diffs)} of {len(cases)} cases differ from rclpy:\n" + "\n".join(diffs)
    # the cases exercise both outcomes and every value type
    assert 40 < sum("error" in r for r in results) < len(results) - 100
    seen_types = {t for r in results if "nodes" in r for node in r["nodes"] for t, _ in node.values()}
    assert seen_types == {"BOOL", "INTEGER", "DOUBLE", "STRING", "BOOL_ARRAY", "INTEGER_ARRAY", "DOUBLE_ARRAY",
                          "STRING_ARRAY", "NOT_SET"}


def test_generated_argument_vectors_give_the_overrides_rclpy_gives(parity):
    cases, results = parity["generated"]
    diffs = _differences(cases, results)
    assert not diffs, f"{len(diffs)} of {len(cases)} cases differ from rclpy:\n" + "\n".join(diffs[:20])
    accepted = [r for r in results if "nodes" in r]
    assert len(accepted) > len(results) // 3 and len(accepted) < len(results)  # both outcomes are exercised
    assert sum(any(node) for r in accepted for node in r["nodes"][1:]) > 20  # wildcard / namespace matches


def test_adapter_errors_name_the_rule_or_the_file(parity):
    cases, results = parity["hand"]
    for case, want in zip(cases, results):
        got = _adapter(case)
        if "error" not in got:
            continue
        argv = case["argv"]
        named = [a for flag, a in zip(argv, argv[1:]) if flag in ("-p", "--param", "--params-file")]
        assert any(repr(a) in got["error"] or a in got["error"] for a in named) or not named, (argv, got)


def test_colons_in_flow_collections_follow_libyaml_0_2(parity):
    cases, results = parity["hand"]
    by_id = {c["id"]: (c, r) for c, r in zip(cases, results)}
    expected = {"value '[x:y]'": ["x:y"], "value '[a, b:c]'": ["a", "b:c"], "value '[a?b]'": ["a?b"],
                "file flow_colon": ["http://x", "b"]}
    for cid, values in expected.items():
        case, want = by_id[cid]
        got = _adapter(case)
        assert got["nodes"][0]["a"] == ["STRING_ARRAY", [["s", v] for v in values]], (cid, got)
        needed = (0, 2, 5) if "?" in cid else (0, 2, 1)
        if _libyaml_at_least(parity["libyaml"], needed):
            assert want == got, (cid, parity["libyaml"], want)
        else:  # an older libyaml in the installed rcl rejects these
            assert "error" in want, (cid, parity["libyaml"], want)


def test_node_prefix_applies_only_to_that_node_in_the_root_namespace():
    ra = arguments.parse_ros_args(["--ros-args", "-p", "gain:=1", "-p", "n:gain:=2.5"])
    assert [k for k, _ in ra.table.sections] == ["/**", "n"]
    assert arguments.overrides_for_node(ra, "/n")["gain"].value == 2.5
    for other in ("/m", "/sim/n", "/n/n"):
        assert arguments.overrides_for_node(ra, other)["gain"].value == 1, other
    # the other order: the "/**" section is created after "n", so it wins for /n too
    ra = arguments.parse_ros_args(["--ros-args", "-p", "n:gain:=2.5", "-p", "gain:=1"])
    assert arguments.overrides_for_node(ra, "/n")["gain"].value == 1


def test_precedence_examples_of_the_module_docstring(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    a: 0\nplant:\n  ros__parameters:\n    a: 2\n")
    over = arguments.overrides_for_node(arguments.parse_ros_args(["--ros-args", "--params-file", str(f),
                                                                  "-p", "a:=1"]), "/plant")
    assert over["a"].value == 2 and over["a"].source == f"{f}:plant"
    over = arguments.overrides_for_node(arguments.parse_ros_args(["--ros-args", "--params-file", str(f),
                                                                  "-p", "plant:a:=1"]), "/plant")
    assert over["a"].value == 1 and over["a"].strict
    over = arguments.overrides_for_node(arguments.parse_ros_args(["--ros-args", "-p", "a:=true", "-p", "a:=5"]),
                                        "/plant")
    assert over["a"].value is True
    over = arguments.overrides_for_node(arguments.parse_ros_args(["--ros-args", "-p", "a:=x", "-p", "a:=1.5"]),
                                        "/plant")
    assert over["a"].value == 1.5


# ============================================================================ C number parsing
def _libc() -> Any:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.strtod.restype = ctypes.c_double
        libc.strtoll.restype = ctypes.c_longlong
        return libc
    except (OSError, AttributeError):
        pytest.skip("no C library to compare with")


def _c_reference(libc: Any, fn: str, text: str) -> Any:
    """The C function's value if it read all of ``text`` with errno 0, else None."""
    buf = ctypes.create_string_buffer(text.encode())
    end = ctypes.c_void_p()
    ctypes.set_errno(0)
    if fn == "strtod":
        value = libc.strtod(buf, ctypes.byref(end))
    else:
        value = libc.strtoll(buf, ctypes.byref(end), 0)
    consumed = (end.value or 0) - ctypes.addressof(buf)
    return value if ctypes.get_errno() == 0 and 0 < consumed == len(text.encode()) else None


def test_strtoll_and_strtod_emulation_equals_the_c_library():
    libc = _libc()
    rng = random.Random(7)
    pieces = ["0x", "1", "0", "9", "7", ".", "e", "E-", "e+", "p", "p-", "inf", "nan", "(", ")", "-", "+", " ",
              "e308", "e-308", "e-320", "e-330", "e-400", "e400", "1074", "p-1074", "p-1022", "p1024", "f", "a",
              "_", "9" * 19]
    texts = ["0x1p-1074", "0x3p-1075", "4.9406564584124654e-324", "2.2250738585072014e-308",
             "1.7976931348623157e308", "1.7976931348623159e308", "0e-999", "0x0p-9999", "-0", "00", "0x.8",
             " 5", "\t-0x10", "nan(ab_1)", "nan(", "INFINITY", "9223372036854775808", "-9223372036854775809",
             "0777", "0xffffffffffffffff"]
    texts += ["".join(rng.choice(pieces) for _ in range(rng.randint(1, 6))) for _ in range(6000)]
    mismatches = []
    for text in texts:
        want_d, got_d = _c_reference(libc, "strtod", text), arguments.c_strtod(text)
        want_i, got_i = _c_reference(libc, "strtoll", text), arguments.c_strtoll(text)
        same_d = (want_d is None and got_d is None) or (
            want_d is not None and got_d is not None
            and (math.isnan(want_d) and math.isnan(got_d) or want_d.hex() == got_d.hex()))
        if not same_d or want_i != got_i:
            mismatches.append((text, want_d, got_d, want_i, got_i))
    assert not mismatches, mismatches[:10]
    assert sum(arguments.c_strtod(t) is not None for t in texts) > 300  # many texts do parse


def test_parse_param_value_follows_rcl_typing():
    assert arguments.parse_param_value("y") is True and arguments.parse_param_value("off") is False
    assert arguments.parse_param_value("010") == 8 and arguments.parse_param_value("08") == 8.0
    assert arguments.parse_param_value("1_000") == "1_000" and arguments.parse_param_value("~") == "~"
    assert math.isnan(arguments.parse_param_value(".nan")) and arguments.parse_param_value("-.inf") == -math.inf
    assert arguments.parse_param_value("[]") is None and arguments.parse_param_value("[[1], 2]") == 2
    with pytest.raises(ArgumentError, match=r"mixing integer and double"):
        arguments.parse_param_value("[1, 2.5]")
    with pytest.raises(ArgumentError, match="mapping"):
        arguments.parse_param_value("{a: 1}")
