#!/usr/bin/env bash
# Make (once) a Debian 13 chroot with DOLFINx 0.9 and run a command in it, with the
# checkout copied to /opt/fdsusp. Usage: .ci/trixie.sh [COMMAND...]   (as root)
set -euo pipefail
root=${FDSUSP_TRIXIE:-/var/tmp/fdsusp-trixie}
repo=$(cd "$(dirname "$0")/.." && pwd)
pkgs="python3-dolfinx-real python3-dolfinx python3-pytest python3-matplotlib python3-tqdm \
python3-scipy python3-venv python3-pip python3-setuptools gcc python3-dev openmpi-bin make git ca-certificates \
libegl1 libgl1-mesa-dri libopenblas0"

if [ ! -e "$root/.fdsusp-ready" ]; then
  command -v debootstrap >/dev/null || { apt-get update -qq; apt-get install -y -qq debootstrap; }
  rm -rf "$root"
  debootstrap --variant=minbase trixie "$root" >/dev/null
  cp /etc/resolv.conf "$root/etc/resolv.conf"
  chroot "$root" apt-get update -qq
  chroot "$root" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $pkgs >/dev/null
  touch "$root/.fdsusp-ready"
fi

cleanup() { for m in dev/shm dev/pts dev sys proc; do umount -l "$root/$m" 2>/dev/null || true; done; }
trap cleanup EXIT
mountpoint -q "$root/proc" || mount -t proc proc "$root/proc"
mountpoint -q "$root/sys" || mount -t sysfs sysfs "$root/sys"
mountpoint -q "$root/dev" || mount --bind /dev "$root/dev"
mountpoint -q "$root/dev/pts" || mount --bind /dev/pts "$root/dev/pts"
mountpoint -q "$root/dev/shm" || mount -t tmpfs tmpfs "$root/dev/shm"
cp /etc/resolv.conf "$root/etc/resolv.conf"
# pip in the chroot (the Makefile installs pyvista from PyPI) trusts the CAs this machine trusts
cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/host-ca-certificates.crt" 2>/dev/null ||
  cp "$root/etc/ssl/certs/ca-certificates.crt" "$root/etc/ssl/certs/host-ca-certificates.crt"

rm -rf "$root/opt/fdsusp"
mkdir -p "$root/opt/fdsusp"
# the working tree as it is, without local venvs, caches and results
tar -C "$repo" --exclude=./.venv --exclude=./results --exclude=.pytest_cache --exclude=__pycache__ \
  -cf - . | tar -C "$root/opt/fdsusp" -xf -
[ $# -gt 0 ] || set -- make test
chroot "$root" env -i HOME=/root PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 CI="${CI:-}" \
  PIP_CERT=/etc/ssl/certs/host-ca-certificates.crt bash -c 'cd /opt/fdsusp && "$@"' bash "$@"
