#!/bin/sh
# Runs a command in a fresh network namespace that has only the loopback interface, so that no
# packet it sends can leave the machine (ARCHITECTURE: tests send nothing to a non-loopback
# address). Where `ip netns` is not permitted (no root, CI containers without CAP_SYS_ADMIN) it
# says so on stderr and runs the command directly; the DDS tests use the localhost-only profile
# either way. Shared memory (/dev/shm) is the host's in both cases.
ns="sprayplan-test-$$"
if command -v ip >/dev/null 2>&1 && ip netns add "$ns" 2>/dev/null; then
  trap 'ip netns del "$ns" 2>/dev/null' EXIT INT TERM
  if ip netns exec "$ns" ip link set lo up; then
    echo "run_in_netns: running in the loopback-only network namespace $ns" >&2
    ip netns exec "$ns" "$@"
    exit $?
  fi
fi
echo "run_in_netns: ip netns not permitted here; running directly" >&2
exec "$@"
