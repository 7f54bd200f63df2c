#!/usr/bin/env bash
# Prunes the build cache outside the clone ($CARGO_TARGET_DIR): every build of a test or
# bench binary leaves the old one behind under a new hash, and they add up to tens of GB.
# In every profile's deps/ folder it keeps, for each binary name, the ones built within 10
# minutes of the newest (one build writes all of its binaries together; a lib and a main
# test target can share a name) and removes the older ones. Cargo rebuilds a removed
# binary if it is needed again. Libraries and incremental state are left alone. Run it
# before a build, never while tests run.
set -euo pipefail
target="${CARGO_TARGET_DIR:-$HOME/.cache/semgeonav/target}"
[ -d "$target" ] || exit 0
python3 - "$target" <<'PY'
import collections, os, stat, sys

target = sys.argv[1]
freed = removed = 0
for profile in ("debug", "release"):
    deps = os.path.join(target, profile, "deps")
    if not os.path.isdir(deps):
        continue
    groups = collections.defaultdict(list)
    for name in os.listdir(deps):
        path = os.path.join(deps, name)
        # Test and bench binaries: executable files named NAME-HASH without an extension.
        if "." in name or "-" not in name:
            continue
        st = os.stat(path)
        if stat.S_ISREG(st.st_mode) and st.st_mode & 0o111:
            groups[name.rsplit("-", 1)[0]].append((st.st_mtime, path, st.st_size))
    for binaries in groups.values():
        newest = max(m for m, _, _ in binaries)
        for mtime, path, size in binaries:
            if mtime < newest - 600:
                os.remove(path)
                freed += size
                removed += 1
print(f"prune-cache: removed {removed} stale test binaries ({freed / 1e9:.1f} GB)")
PY
