"""The worker-kill race, counted: the two tests that SIGKILL a worker mid-sweep, run again and
again outside the suite, each round a pytest process of its own (its own clusters), and the
failures counted with their messages.

The tests: ``tests/cluster/test_faults.py::test_a_worker_killed_mid_sweep`` (a worker of a
``cluster/local.sh``-style cluster sharing the results folder) and
``tests/cluster/test_unshared.py::test_a_worker_killed_mid_sweep_loses_and_doubles_nothing``
(workers without the results folder, shipping their run files back). A race in the sweep's
bookkeeping once showed as "5 of 6 runs stored, 1 failed" about once in 8 to 20 runs
(fixed in de920b9). Results, rewritten after every round so that a stopped loop keeps what
it counted, go to ``benchmarks/results/kill_race.json`` and ``.md``::

    PYTHONPATH=. python benchmarks/kill_race.py --rounds 100
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
TESTS = (
    "tests/cluster/test_faults.py::test_a_worker_killed_mid_sweep",
    "tests/cluster/test_unshared.py::test_a_worker_killed_mid_sweep_loses_and_doubles_nothing",
)


def one_round() -> dict[str, str]:
    """Each test's outcome in one pytest process: ``passed``, or the failure's first line."""
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.xml"
        subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={report}",
             *TESTS],
            cwd=ROOT, capture_output=True, text=True, check=False,
        )  # fmt: skip
        outcome = dict.fromkeys(TESTS, "not run")
        if not report.exists():
            return outcome
        for case in ET.parse(report).getroot().iter("testcase"):
            name = f"{case.get('file') or case.get('classname', '').replace('.', '/') + '.py'}"
            test = next((t for t in TESTS if t.endswith("::" + str(case.get("name")))), name)
            problem = case.find("failure")
            if problem is None:
                problem = case.find("error")
            text = problem.get("message", "failed").splitlines()[0] if problem is not None else ""
            outcome[test] = text[:300] if problem is not None else "passed"
        return outcome


def markdown(doc: dict) -> str:
    lines = [
        "# The worker-kill race, counted",
        "",
        f"`{doc['command']}` (started {doc['started']}, {doc['rounds']} rounds run)",
        "",
        "| test | rounds | passed | failed |",
        "| --- | --- | --- | --- |",
    ]
    for test in TESTS:
        outcomes = [r[test] for r in doc["runs"]]
        passed = outcomes.count("passed")
        lines.append(f"| `{test}` | {len(outcomes)} | {passed} | {len(outcomes) - passed} |")
    failures = [(i, t, r[t]) for i, r in enumerate(doc["runs"]) for t in TESTS if r[t] != "passed"]
    lines += ["", "Failures:" if failures else "No failures."]
    lines += [f"- round {i + 1}, `{t.split('::')[1]}`: {m}" for i, t, m in failures]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=100)
    parser.add_argument("--name", default="kill_race")
    args = parser.parse_args()
    doc = {
        "command": "PYTHONPATH=. python benchmarks/kill_race.py " + " ".join(sys.argv[1:]),
        "started": datetime.now(UTC).isoformat(timespec="seconds"),
        "rounds": 0,
        "runs": [],
    }
    for k in range(args.rounds):
        start = time.perf_counter()
        doc["runs"].append(one_round())
        doc["rounds"] = k + 1
        (RESULTS / f"{args.name}.json").write_text(json.dumps(doc, indent=1) + "\n")
        (RESULTS / f"{args.name}.md").write_text(markdown(doc))
        print(f"round {k + 1}: {doc['runs'][-1]} ({time.perf_counter() - start:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
