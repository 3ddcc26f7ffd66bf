#!/usr/bin/env bash
# expect_corrupt_error.sh BASE PATCH CORRUPT [--scenario TEMPLATE SCENARIO] -- FFR EXPECTED ARGS...:
# makes CORRUPT from the artifact BASE as PATCH says (tests/cli/corrupt.py; with --scenario also
# SCENARIO from TEMPLATE, naming CORRUPT), then checks FFR ARGS... as expect_error.sh does. An
# EXPECTED file whose first line starts with "re:" holds a regular expression (a message that
# quotes a content hash or a build path).
set -u
here=$(cd "$(dirname "$0")" && pwd)
base=$1; patch=$2; corrupt=$3; shift 3
extra=()
if [ "$1" = "--scenario" ]; then extra=("$2" "$3"); shift 3; fi
[ "$1" = "--" ] || { echo "usage: expect_corrupt_error.sh BASE PATCH CORRUPT [--scenario T S] -- FFR EXPECTED ARGS..."; exit 1; }
shift
python3 "$here/corrupt.py" "$base" "$patch" "$corrupt" "${extra[@]}" || { echo "cannot make $corrupt"; exit 1; }
ffr=$1; expected=$2; shift 2
first=$(head -n 1 "$expected")
case $first in re:*) expected=$first ;; esac
exec "$here/expect_error.sh" "$ffr" "$expected" "$@"
