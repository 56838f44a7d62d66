#!/usr/bin/env bash
# Mutation testing of the compiler and the scene math with mutmut ([tool.mutmut] in
# pyproject.toml): CPU tests only, on a copy of the tree, so that nobody else sees the
# mutants. Not part of `make test`: a full run takes hours on two cores.
#
#   tools/mutate_python.sh [run] [PACKAGE...]   mutate and test, then print the scores
#   tools/mutate_python.sh sample N [PACKAGE...] a seeded random sample of N mutants not
#                                               yet run (a score estimate in minutes)
#   tools/mutate_python.sh report               the scores of the last run
#   tools/mutate_python.sh kills TEST MUTANT... which of these mutants TEST kills
#
# PACKAGE: phases (himalaya/graph/phases and compiler.py, the core), graph (all of
# himalaya/graph but the executor), scene (the scene math); none: everything configured.
# The copy lives in $MUTATE_TREE (default /tmp/himalaya-mutate-py) and keeps mutmut's
# results: a second run tests only mutants of functions that changed. Set
# MUTATE_MAX_CHILDREN (default: the number of cores) to share the machine. mutmut resets
# the verdicts of every function whose source or covering tests changed since its last
# run, so while others edit the tree, set MUTATE_NO_COPY=1 on later runs of one campaign
# to keep measuring the copy made first.
# Score: killed (timeouts included) / (killed + survived); "no tests" are mutants of
# functions no selected test calls, listed apart.
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
TREE=${MUTATE_TREE:-/tmp/himalaya-mutate-py}
PY=${MUTATE_PYTHON:-$REPO/.venv/bin/python}
export HIMALAYA_ASSETS=${HIMALAYA_ASSETS:-$REPO/../shared/assets}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/himalaya-runtime-$(id -u)}
mkdir -p -m 700 "$XDG_RUNTIME_DIR"
"$PY" -c 'import mutmut' 2>/dev/null || {
    echo "mutmut is not installed in $PY: pip install -e '.[mutation]'" >&2
    exit 2
}

patterns_of() {
    case "$1" in
        phases) echo '"himalaya/graph/phases/*", "himalaya/graph/compiler.py"' ;;
        graph) echo '"himalaya/graph/*"' ;;
        scene) "$PY" - "$REPO/pyproject.toml" <<'EOF'
import sys, tomllib
paths = tomllib.load(open(sys.argv[1], "rb"))["tool"]["mutmut"]["only_mutate"]
print(", ".join(f'"{p}"' for p in paths if p.startswith("himalaya/scene/")))
EOF
        ;;
        *) echo "unknown package '$1' (phases, graph, scene)" >&2; exit 2 ;;
    esac
}

# The files git sees (tracked, and untracked but not ignored), mtimes kept so that mutmut
# knows which sources changed since its last run.
copy_tree() {
    if [ -n "${MUTATE_NO_COPY:-}" ] && [ -d "$TREE" ]; then return; fi
    mkdir -p "$TREE"
    (cd "$REPO" && git ls-files -z --cached --others --exclude-standard) |
        (cd "$REPO" && tar --null -T - --ignore-failed-read -cf - 2>/dev/null) |
        (cd "$TREE" && tar -xf -)
}

# Narrow only_mutate in the copy's pyproject.toml to the packages asked for.
select_packages() {
    local joined=""
    for p in "$@"; do joined="${joined:+$joined, }$(patterns_of "$p")"; done
    "$PY" - "$TREE/pyproject.toml" "$joined" <<'EOF'
import re, sys
path, patterns = sys.argv[1], sys.argv[2]
text = open(path).read()
text, n = re.subn(r"^only_mutate = \[.*?\]", f"only_mutate = [{patterns}]", text,
                  count=1, flags=re.M | re.S)
assert n == 1, "no only_mutate in [tool.mutmut]"
open(path, "w").write(text)
EOF
    # mutmut's map of tests to functions only covers what the last run mutated: a new
    # selection needs it traced again
    if [ "$(cat "$TREE/.mutate-selection" 2>/dev/null)" != "$joined" ]; then
        rm -f "$TREE/mutants/mutmut-stats.json"
        echo "$joined" > "$TREE/.mutate-selection"
    fi
    # a file a run with other packages left unmutated has a fresh copy in mutants/ and no
    # results: mutmut would take that copy for its mutants, so drop it
    (cd "$TREE" && "$PY" - "$joined" <<'EOF'
import fnmatch, pathlib, sys
patterns = [p.strip().strip('"') for p in sys.argv[1].split(",")]
for copy in pathlib.Path("mutants/himalaya").rglob("*.py"):
    source = copy.relative_to("mutants").as_posix()
    if any(fnmatch.fnmatch(source, p) for p in patterns) and not copy.with_name(
            copy.name + ".meta").exists():
        copy.unlink()
EOF
    )
}

report() {
    cd "$TREE"
    "$PY" -m mutmut results --all true > "$TREE/mutmut-results.txt" 2>/dev/null
    "$PY" - "$TREE/mutmut-results.txt" <<'EOF'
import collections
import re
import sys

by = collections.defaultdict(collections.Counter)
survivors = collections.defaultdict(list)
for line in open(sys.argv[1]):
    m = re.match(r"\s+(\S+): (.+)$", line)
    if not m:
        continue
    name, status = m.groups()
    module = re.split(r"\.x[_\u01c1]", name)[0]
    by[module][status] += 1
    if ".phases." in module:  # the phases also add up as one package
        by[module.rsplit(".", 1)[0] + " (all)"][status] += 1
    if status == "survived":
        survivors[module].append(name)
print(f"{'package / module':45} {'killed/judged':>14} {'score':>6} {'no tests':>9} "
      f"{'not run':>8}")
for key in sorted(by):
    c = by[key]
    killed = c["killed"] + c["timeout"]
    judged = killed + c["survived"]
    score = f"{100 * killed / judged:.0f}%" if judged else "-"
    print(f"{key:45} {f'{killed}/{judged}':>14} {score:>6} {c['no tests']:>9} "
          f"{c['not checked']:>8}")
print()
for module in sorted(survivors):
    print(f"survivors in {module} ({len(survivors[module])}):")
    for name in survivors[module]:
        print("   ", name)
EOF
}

kills() {
    local test=$1
    shift
    [ -d "$TREE/mutants" ] || { echo "no mutants in $TREE: run first" >&2; exit 2; }
    cp "$REPO/$test" "$TREE/mutants/$test"
    cd "$TREE/mutants"
    for m in "$@"; do
        if MUTANT_UNDER_TEST=$m "$PY" -m pytest -x -q -p no:cacheprovider -m "not gpu" \
            "$test" >/dev/null 2>&1; then
            echo "survived $m"
        else
            echo "killed $m"
        fi
    done
}

run_mutmut() {
    cd "$TREE"
    "$PY" -m mutmut run --max-children "${MUTATE_MAX_CHILDREN:-$(nproc)}" "$@" \
        > "$TREE/mutmut-run.log" 2>&1 || { tail -c 2000 "$TREE/mutmut-run.log"; exit 1; }
    tail -c 300 "$TREE/mutmut-run.log" | tr '\r' '\n' | tail -3
}

# Mutants of the selected packages that have no result yet, a seeded sample of them.
sample_names() {
    cd "$TREE"
    "$PY" -c 'from mutmut.__main__ import create_mutants; create_mutants(1)' >/dev/null
    "$PY" -m mutmut results --all true 2>/dev/null | awk '/: not checked$/ {print $1}' |
        tr -d ':' | shuf -n "$1" --random-source=<(yes "${MUTATE_SEED:-0}")
}

command=${1:-run}
case "$command" in
    report) report ;;
    sample)
        count=$2
        shift 2
        copy_tree
        if [ $# -gt 0 ]; then select_packages "$@"; fi
        mapfile -t names < <(sample_names "$count")
        echo "running ${#names[@]} sampled mutants"
        if [ ${#names[@]} -gt 0 ]; then run_mutmut "${names[@]}"; fi
        report
        ;;
    kills) shift; kills "$@" ;;
    run | *)
        [ "$command" = run ] && shift || true
        copy_tree
        if [ $# -gt 0 ]; then select_packages "$@"; fi
        run_mutmut
        report
        ;;
esac
