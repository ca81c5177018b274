#!/usr/bin/env bash
# make arm-check: the flight-side tests under an emulated aarch64 Python.
#
# 1. host tools: qemu-user-static, binfmt-support, debootstrap (apt-get if missing);
# 2. binfmt: register qemu-aarch64 (mount binfmt_misc, update-binfmts --enable);
# 3. rootfs: a Debian bookworm arm64 chroot (debootstrap --foreign + --second-stage under
#    qemu) with python3, python3-venv, python3-pip from Debian, in .cache/arm/rootfs,
#    from the same mirror the host's apt uses;
# 4. wheels: aarch64 wheels of [project] dependencies + pytest, pytest-timeout,
#    hypothesis, fetched with `pip download --platform manylinux2014_aarch64
#    --only-binary=:all:` into .cache/arm/wheels, plus a wheel of bolas itself;
# 5. a venv /opt/bolas/venv inside the chroot (the board's layout), `pip install
#    --no-index --find-links` only: bolas with no extras, then the test tools;
# 6. a copy of the working tree in the chroot's /src, and pytest on tests/fsw, tests/hal,
#    tests/drivers, tests/deploy (those that exist).
# Steps 1-5 are cached: a second run reuses the rootfs, the wheels and the venv and only
# reinstalls what changed (the bolas wheel every run, deps when pyproject.toml changes).
#
# Needs root (debootstrap, chroot, mount). Environment overrides:
#   BOLAS_ARM_CACHE   cache folder                     (default: <repo>/.cache/arm)
#   BOLAS_ARM_MIRROR  Debian mirror for debootstrap    (default: the host's apt mirror)
#   BOLAS_ARM_SUITE   Debian suite                     (default: bookworm, Python 3.11)
#   BOLAS_ARM_TESTS   test paths, space separated      (default: the flight-side subset)
#   PYTEST_ARGS       extra pytest arguments
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
CACHE=${BOLAS_ARM_CACHE:-$REPO/.cache/arm}
ROOTFS=$CACHE/rootfs
WHEELS=$CACHE/wheels
DIST=$CACHE/dist
SUITE=${BOLAS_ARM_SUITE:-bookworm}
PYVER=3.11
VENV=/opt/bolas/venv
T_START=$(date +%s)

log() { printf '[arm-check %4ss] %s\n' "$(($(date +%s) - T_START))" "$*"; }
die() { printf '[arm-check] ERROR: %s\n' "$*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || die "needs root (debootstrap, chroot and mount); run it as root or with sudo"
[ "$(uname -m)" = "x86_64" ] || [ "$(uname -m)" = "aarch64" ] || log "host is $(uname -m)"

HOST_PY=$REPO/.venv/bin/python
[ -x "$HOST_PY" ] || HOST_PY=$(command -v python3) || die "no host python3"

# ------------------------------------------------------------------ 1. host tools
need_pkgs=()
command -v qemu-aarch64-static >/dev/null || need_pkgs+=(qemu-user-static)
command -v update-binfmts >/dev/null || need_pkgs+=(binfmt-support)
command -v debootstrap >/dev/null || need_pkgs+=(debootstrap)
if [ ${#need_pkgs[@]} -gt 0 ]; then
    command -v apt-get >/dev/null || die "missing ${need_pkgs[*]} and no apt-get to install them"
    log "installing ${need_pkgs[*]}"
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
        qemu-user-static binfmt-support debootstrap
fi
QEMU=$(command -v qemu-aarch64-static)

# ------------------------------------------------------------------ 2. binfmt
binfmt_ok() { [ -r /proc/sys/fs/binfmt_misc/qemu-aarch64 ] &&
    head -n1 /proc/sys/fs/binfmt_misc/qemu-aarch64 | grep -qx enabled; }
if [ "$(uname -m)" = "aarch64" ]; then
    BINFMT=native
elif binfmt_ok; then
    BINFMT=yes
else
    [ -e /proc/sys/fs/binfmt_misc/register ] ||
        mount -t binfmt_misc binfmt_misc /proc/sys/fs/binfmt_misc 2>/dev/null || true
    update-binfmts --enable qemu-aarch64 2>/dev/null || true
    if binfmt_ok; then BINFMT=yes; else BINFMT=no; fi
fi
if [ "$BINFMT" = no ]; then
    # Without binfmt_misc the kernel cannot run aarch64 binaries by itself: debootstrap's
    # second stage (dpkg, maintainer scripts) and every subprocess a test starts need it.
    die "binfmt_misc is not available (mount -t binfmt_misc and update-binfmts --enable \
qemu-aarch64 both failed), so the arm64 chroot cannot run; see docs/deployment.md"
fi
log "binfmt qemu-aarch64: $BINFMT ($QEMU)"

# ------------------------------------------------------------------ 3. rootfs
host_mirror() {
    # first Debian archive URI of the host's apt sources (deb822 .sources or one-line .list)
    local f
    for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.sources /etc/apt/sources.list.d/*.list; do
        [ -r "$f" ] || continue
        awk '
            /^[[:space:]]*#/ { next }
            /^URIs:/ { for (i = 2; i <= NF; i++) if ($i ~ /\/debian\/?$/) { print $i; exit } }
            /^deb[[:space:]]/ { for (i = 2; i <= NF; i++) if ($i ~ /\/debian\/?$/) { print $i; exit } }
        ' "$f"
    done | head -n1
}
MIRROR=${BOLAS_ARM_MIRROR:-$(host_mirror)}
MIRROR=${MIRROR:-http://deb.debian.org/debian}

mkdir -p "$CACHE"
exec 9>"$CACHE/.lock"
flock -n 9 || die "another arm-check is using $CACHE"

# Mounts left by a run that was killed (the EXIT trap below did not run): unmount them
# before anything under the rootfs is removed or re-mounted.
leftover_mounts() { awk -v r="$ROOTFS/" 'index($2, r) == 1 { print $2 }' /proc/mounts | sort -r; }
for m in $(leftover_mounts); do umount -l "$m" || die "cannot unmount leftover $m"; done

mounted=()
cleanup() {
    local i
    for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount -l "${mounted[i]}" 2>/dev/null || true; done
}
trap cleanup EXIT
mount_in() { # mount_in <what> <where-in-rootfs> [mount args...]
    local what=$1 where=$ROOTFS$2
    shift 2
    mkdir -p "$where"
    mountpoint -q "$where" && return 0
    mount "$@" "$what" "$where"
    mounted+=("$where")
}
in_chroot() { chroot "$ROOTFS" /usr/bin/env -i HOME=/root LANG=C.UTF-8 \
    PATH=$VENV/bin:/usr/sbin:/usr/bin:/sbin:/bin "$@"; }

if [ ! -e "$ROOTFS/.bolas-rootfs-ok" ]; then
    log "rootfs: debootstrap $SUITE arm64 from $MIRROR (first stage)"
    rm -rf "$ROOTFS"
    mkdir -p "$ROOTFS"
    debootstrap --arch=arm64 --foreign --variant=minbase \
        --include=python3,python3-venv,python3-pip \
        "$SUITE" "$ROOTFS" "$MIRROR"
    install -D -m 0755 "$QEMU" "$ROOTFS/usr/bin/qemu-aarch64-static"
    log "rootfs: second stage under qemu (unpacks and configures every package)"
    chroot "$ROOTFS" /debootstrap/debootstrap --second-stage ||
        die "debootstrap second stage failed (log: $ROOTFS/debootstrap/debootstrap.log)"
    touch "$ROOTFS/.bolas-rootfs-ok"
else
    log "rootfs: cached ($ROOTFS)"
fi
[ -x "$ROOTFS/usr/bin/qemu-aarch64-static" ] || install -D -m 0755 "$QEMU" "$ROOTFS/usr/bin/qemu-aarch64-static"
mount_in proc /proc -t proc
# the rootfs's own /dev nodes (debootstrap made them), not a bind of the host's /dev: a
# private devpts instance for the pty tests (/dev/ptmx resolves to the pts next to it)
# and a tmpfs /dev/shm, so nothing mounted here can show up in the host's /dev.
mount_in devpts /dev/pts -t devpts -o newinstance,ptmxmode=0666,mode=0620
mount_in tmpfs /dev/shm -t tmpfs -o mode=1777
mount_in tmpfs /tmp -t tmpfs
CHROOT_PY=$(in_chroot /usr/bin/python3 -c 'import platform, sys; print(platform.machine(), sys.version.split()[0])')
log "chroot python3: $CHROOT_PY"
case "$CHROOT_PY" in "aarch64 $PYVER".*) ;; *) die "chroot python is '$CHROOT_PY', expected aarch64 $PYVER.x" ;; esac

# ------------------------------------------------------------------ 4. wheels
mkdir -p "$WHEELS" "$DIST"
"$HOST_PY" - "$REPO/pyproject.toml" >"$CACHE/requirements.new" <<'EOF'
import sys, tomllib
deps = tomllib.load(open(sys.argv[1], "rb"))["project"]["dependencies"]
print("\n".join(deps + ["pytest>=8", "pytest-timeout>=2.3", "hypothesis>=6.100"]))
EOF
if cmp -s "$CACHE/requirements.new" "$CACHE/requirements.txt" && [ -e "$WHEELS/.bolas-wheels-ok" ]; then
    log "wheels: cached ($(ls "$WHEELS" | grep -c '\.whl$') in $WHEELS)"
else
    log "wheels: pip download for manylinux2014_aarch64 / cp311"
    rm -f "$WHEELS/.bolas-wheels-ok"
    # manylinux2014 = glibc 2.17; bookworm's glibc 2.36 also runs manylinux_2_28 wheels,
    # so that tag is offered too (pip expands each manylinux tag to all older ones).
    "$HOST_PY" -m pip download --quiet --disable-pip-version-check \
        --only-binary=:all: --python-version "$PYVER" --implementation cp --abi cp311 \
        --platform manylinux2014_aarch64 --platform manylinux_2_28_aarch64 \
        -d "$WHEELS" -r "$CACHE/requirements.new"
    mv "$CACHE/requirements.new" "$CACHE/requirements.txt"
    touch "$WHEELS/.bolas-wheels-ok"
    rm -f "$ROOTFS/.bolas-venv-deps"
fi
rm -f "$CACHE/requirements.new"
log "src: copying the working tree to /src"
rm -rf "$ROOTFS/src"
mkdir -p "$ROOTFS/src"
if git -C "$REPO" rev-parse --git-dir >/dev/null 2>&1; then
    (cd "$REPO" && git ls-files -z -co --exclude-standard |
        while IFS= read -r -d '' f; do [ -f "$f" ] && printf '%s\0' "$f"; done |
        tar --null -T - -cf -) | tar -xf - -C "$ROOTFS/src"
else
    (cd "$REPO" && tar --exclude=.venv --exclude=.cache --exclude=__pycache__ -cf - .) |
        tar -xf - -C "$ROOTFS/src"
fi
log "wheels: building the bolas wheel (no deps) from that copy"
rm -rf "$DIST"/*.whl
"$HOST_PY" -m pip wheel --quiet --disable-pip-version-check --no-deps -w "$DIST" "$ROOTFS/src" \
    >"$CACHE/wheel.log" 2>&1 || die "could not build the bolas wheel (see $CACHE/wheel.log)"
rm -rf "$ROOTFS/src/build" "$ROOTFS/src"/*.egg-info

# ------------------------------------------------------------------ 5. venv
mount_in "$WHEELS" /wheels --bind -o ro
mount_in "$DIST" /dist --bind -o ro
cp "$CACHE/requirements.txt" "$ROOTFS/tmp/requirements.txt"
if [ ! -x "$ROOTFS$VENV/bin/python" ]; then
    log "venv: python3 -m venv $VENV (in the chroot)"
    in_chroot /usr/bin/python3 -m venv "$VENV"
fi
if [ ! -e "$ROOTFS/.bolas-venv-deps" ]; then
    log "venv: pip install --no-index: the core deps, pytest, pytest-timeout, hypothesis"
    in_chroot "$VENV/bin/pip" install --quiet --disable-pip-version-check --no-index \
        --find-links /wheels -r /tmp/requirements.txt
    touch "$ROOTFS/.bolas-venv-deps"
fi
# bolas itself, no extras, offline: what the board gets (docs/deployment.md); pip check
# then proves every core dependency it declares is installed from the aarch64 wheels.
WHL=$(cd "$DIST" && ls bolas-*.whl | head -n1)
in_chroot "$VENV/bin/pip" install --quiet --disable-pip-version-check --no-index \
    --find-links /wheels --force-reinstall --no-deps "/dist/$WHL"
in_chroot "$VENV/bin/pip" check
SIM_PRESENT=$(in_chroot "$VENV/bin/python" -c '
import importlib.util as u
print(" ".join(m for m in ("scipy", "numba", "matplotlib", "mujoco", "coal", "pymsis")
               if u.find_spec(m)))')
[ -z "$SIM_PRESENT" ] || die "simulator-only libraries installed in the flight venv: $SIM_PRESENT"
in_chroot "$VENV/bin/bolas" --help >/dev/null ||
    die "the bolas entry point fails in the flight venv (core dependencies only)"
log "venv: ok ($(in_chroot "$VENV/bin/pip" list --format=freeze 2>/dev/null | wc -l) packages, no simulator libraries)"

# ------------------------------------------------------------------ 6. tests
if [ -n "${BOLAS_ARM_TESTS:-}" ]; then
    read -r -a TESTS <<<"$BOLAS_ARM_TESTS"
else
    TESTS=()
    for t in tests/fsw tests/hal tests/drivers tests/deploy; do
        [ -d "$REPO/$t" ] && TESTS+=("$t")
    done
fi
log "tests: pytest ${TESTS[*]} (aarch64, emulated)"
set +e
# deploy/arm/pytest_arm.py: hypothesis profile without per-example deadlines (emulation is
# 10-50x slower than native, a wall-clock deadline would measure qemu, not the code).
chroot "$ROOTFS" /usr/bin/env -i HOME=/root LANG=C.UTF-8 PATH=$VENV/bin:/usr/bin:/bin \
    PYTHONPATH=/src/deploy/arm PYTHONDONTWRITEBYTECODE=1 \
    /bin/sh -c 'cd /src && exec "$0" "$@"' "$VENV/bin/python" -m pytest -p pytest_arm \
    -p no:cacheprovider -q "${TESTS[@]}" ${PYTEST_ARGS:-}
rc=$?
set -e
log "done: pytest exit $rc"
exit $rc
