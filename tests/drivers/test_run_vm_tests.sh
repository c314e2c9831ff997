#!/usr/bin/env bash
# run_vm_tests.sh with a VM that cannot run (a stand-in can-vm.sh that fails like a crashed VM,
# exit 125): outside CI it skips (77), with CI=true it must fail (1), never skip.
set -u
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat >"$tmp/can-vm.sh" <<'VM'
echo "can-vm: ERROR: VM exited (qemu status 1) without reporting a result - kernel panic or crash?" >&2
exit 125
VM
fail=0
check() {  # check EXPECTED_RC ENV...
  local want=$1
  shift
  env -u CI "$@" WHEELLEG_CAN_VM="$tmp/can-vm.sh" bash "$HERE/run_vm_tests.sh" /bin/true >"$tmp/out" 2>&1
  local rc=$?
  if [ "$rc" != "$want" ]; then
    echo "FAIL: $* -> exit $rc, expected $want"
    cat "$tmp/out"
    fail=1
  else
    echo "ok: $* -> exit $rc ($(tail -1 "$tmp/out"))"
  fi
}
check 77
check 1 CI=true
check 1 WHEELLEG_REQUIRE_VM=1
check 77 CI=false
exit $fail
