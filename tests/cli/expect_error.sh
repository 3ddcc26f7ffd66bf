#!/usr/bin/env bash
# expect_error.sh FFR EXPECTED ARGS...: runs FFR ARGS..., requires exit code 2, the first line
# of stderr equal to the first line of the file EXPECTED, numbers compared within a tolerance
# (or, when EXPECTED is "re:REGEX",
# matching the extended regular expression REGEX: for messages with build paths), nothing on
# stdout and no output folder or file left behind (the -o target must not exist afterwards).
set -u
ffr=$1; expected_file=$2; shift 2
out_target=""
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  if [ "${args[$i]}" = "-o" ]; then out_target=${args[$((i + 1))]}; fi
done
[ -n "$out_target" ] && rm -rf "$out_target"
stdout=$("$ffr" "$@" 2>/tmp/ffr_expect_err.$$); rc=$?
first=$(head -n 1 /tmp/ffr_expect_err.$$); rm -f /tmp/ffr_expect_err.$$
status=0
if [ "$rc" -ne 2 ]; then echo "exit code $rc, expected 2"; status=1; fi
case $expected_file in
  re:*) regex=${expected_file#re:}
        if ! printf '%s\n' "$first" | grep -Eq -- "$regex"; then
          printf 'stderr: %s\nwanted: /%s/\n' "$first" "$regex"; status=1
        fi ;;
  *) want=$(head -n 1 "$expected_file")
     # Numbers in the message are compared as numbers (tests/cli/compare_message.py states the
     # tolerance), the text between them exactly.
     if ! why=$(python3 "$(dirname "$0")/compare_message.py" "$first" "$want"); then
       printf 'stderr: %s\nwanted: %s\n%s\n' "$first" "$want" "$why"; status=1
     fi ;;
esac
if [ -n "$stdout" ]; then echo "unexpected stdout: $stdout"; status=1; fi
if [ -n "$out_target" ] && [ -e "$out_target" ]; then echo "output $out_target was left behind"; status=1; fi
exit $status
