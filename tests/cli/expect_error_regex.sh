#!/usr/bin/env bash
# expect_error_regex.sh FFR REGEX ARGS...: like expect_error.sh, but the first line of stderr
# must match the extended regular expression REGEX (for messages that contain build paths).
set -u
ffr=$1; regex=$2; shift 2
out_target=""
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  if [ "${args[$i]}" = "-o" ]; then out_target=${args[$((i + 1))]}; fi
done
[ -n "$out_target" ] && rm -rf "$out_target"
err=$(mktemp)
stdout=$("$ffr" "$@" 2>"$err"); rc=$?
first=$(head -n 1 "$err"); rm -f "$err"
status=0
if [ "$rc" -ne 2 ]; then echo "exit code $rc, expected 2"; status=1; fi
if ! printf '%s\n' "$first" | grep -Eq -- "$regex"; then
  printf 'stderr: %s\nwanted: /%s/\n' "$first" "$regex"; status=1
fi
if [ -n "$stdout" ]; then echo "unexpected stdout: $stdout"; status=1; fi
if [ -n "$out_target" ] && [ -e "$out_target" ]; then echo "output $out_target was left behind"; status=1; fi
exit $status
