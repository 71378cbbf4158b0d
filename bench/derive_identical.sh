#!/bin/bash
# Two polesynth binaries on `derive --json` of every pole set of specs/,
# bench/specs/ and tests/data/ (plus any spec given): prints `same`/`DIFF`
# per set, exits 1 when any output differs.
#   bench/derive_identical.sh BEFORE AFTER [SPEC.toml ...]
B=$1; A=$2; shift 2
fail=0
for f in specs/*.toml bench/specs/*.toml tests/data/*.toml "$@"; do
  sets=$(python3 -c "import tomllib,sys; d=tomllib.load(open('$f','rb')); print(' '.join(p['name'] for p in d.get('poles',[])))")
  for s in $sets; do
    ob=$(timeout 300 $B derive $f --json --poles $s 2>&1; echo "rc=$?")
    oa=$(timeout 300 $A derive $f --json --poles $s 2>&1; echo "rc=$?")
    if [ "$ob" == "$oa" ]; then echo "same $f $s $(echo "$oa" | tail -1) $(echo "$oa" | md5sum | cut -c1-8)"; else echo "DIFF $f $s"; fail=1; fi
  done
done
exit $fail
