#!/usr/bin/env bash
# Makes SWI-Prolog 9.2 or newer available as $PREFIX/bin/swipl.
# Uses the system's swipl when it is new enough; otherwise (Debian 12) unpacks the
# Debian 13 build into $PREFIX without touching the system's package database.
set -euo pipefail

PREFIX=${1:?usage: install-swipl.sh PREFIX}
mkdir -p "$PREFIX/bin"
PREFIX=$(cd "$PREFIX" && pwd)
WRAPPER="$PREFIX/bin/swipl"
MIN_VERSION=90122   # janus-swi needs 9.1.22

version_of() { "$1" --dump-runtime-variables 2>/dev/null | sed -n 's/^PLVERSION="\([0-9]*\)";/\1/p'; }

if [ -x "$WRAPPER" ] && [ "$(version_of "$WRAPPER")" -ge $MIN_VERSION ] 2>/dev/null; then
  exit 0
fi

system_swipl=$(command -v swipl || true)
if [ -n "$system_swipl" ] && [ "$system_swipl" != "$WRAPPER" ] \
   && [ "$(version_of "$system_swipl")" -ge $MIN_VERSION ] 2>/dev/null; then
  ln -sf "$system_swipl" "$WRAPPER"
  echo "using the system's SWI-Prolog: $system_swipl"
  exit 0
fi

# The Debian mirror is read from this system's apt configuration, never hard-coded.
mirror=""
if [ -f /etc/apt/sources.list.d/debian.sources ]; then
  mirror=$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources)
fi
if [ -z "$mirror" ] && [ -f /etc/apt/sources.list ]; then
  mirror=$(awk '$1 == "deb" {for (i = 2; i <= NF; i++) if ($i ~ /^[a-z]+:\/\//) {print $i; exit}}' /etc/apt/sources.list)
fi
if [ -z "$mirror" ]; then
  echo "install-swipl: no Debian mirror found in /etc/apt; install SWI-Prolog 9.2 or newer and put swipl on PATH" >&2
  exit 1
fi

echo "installing SWI-Prolog 9.2 (Debian 13 build) into $PREFIX"
apt_dir="$PREFIX/apt"
rm -rf "$apt_dir" "$PREFIX/root"
mkdir -p "$apt_dir/lists/partial" "$apt_dir/debs" "$PREFIX/root"
chmod 777 "$apt_dir/debs"
echo "deb $mirror trixie main" > "$apt_dir/sources.list"
apt_opts=(-o "Dir::Etc::SourceList=$apt_dir/sources.list" -o Dir::Etc::SourceParts=/dev/null
          -o "Dir::State::Lists=$apt_dir/lists" -o "Dir::Cache=$apt_dir/cache"
          -o Debug::NoLocking=1 -o APT::Get::List-Cleanup=0)
mkdir -p "$apt_dir/cache/archives/partial"
apt-get "${apt_opts[@]}" -qq update
(cd "$apt_dir/debs" && apt-get "${apt_opts[@]}" -qq download swi-prolog-core swi-prolog-core-packages)
for deb in "$apt_dir"/debs/*.deb; do dpkg -x "$deb" "$PREFIX/root"; done
rm -rf "$apt_dir"

root="$PREFIX/root"
libdir="$root/usr/lib/x86_64-linux-gnu"
home="$root/usr/lib/swi-prolog"
# Trixie's tcmalloc needs a newer glibc; the executable takes the system's instead.
rm -f "$libdir"/libtcmalloc_minimal*
if ! ldconfig -p | grep -q libtcmalloc_minimal.so.4; then
  if [ "$(id -u)" = 0 ]; then
    apt-get -qq update && apt-get install -y -qq libtcmalloc-minimal4 >/dev/null
  else
    echo "install-swipl: needs libtcmalloc-minimal4; run: sudo apt-get install libtcmalloc-minimal4" >&2
    exit 1
  fi
fi
# janus-swi links -lswipl from PLLIBDIR, where Debian keeps no libswipl.so.
so=$(cd "$libdir" && ls libswipl.so.*.*.* | head -n 1)
arch_dir="$home/lib/x86_64-linux"
mkdir -p "$arch_dir"
ln -sf "../../../x86_64-linux-gnu/$so" "$arch_dir/libswipl.so"
ln -sf "../../../x86_64-linux-gnu/$so" "$arch_dir/libswipl.so.9"

cat > "$WRAPPER" <<WRAP
#!/bin/sh
export SWI_HOME_DIR="$home"
export LD_LIBRARY_PATH="$libdir\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
exec "$root/usr/bin/swipl" "\$@"
WRAP
chmod +x "$WRAPPER"
# dpkg -x skips the postinst that builds the autoload index.
"$WRAPPER" -q -g "make_library_index(swi(library))" -t halt
echo "SWI-Prolog $("$WRAPPER" --version)"
