#!/usr/bin/env bash
# Make sure the Debian packages needed for headless OpenGL (EGL/Mesa), shader
# validation (glslang), a bake's HLSL target (spirv-cross), the browser check
# (chromium) and the font of the figures' labels (fonts-dejavu-core: DejaVu Sans
# has the captions' § and Greek) are installed. A bake's WGSL target also needs
# naga (not a Debian package: cargo install naga-cli --version 30.0.1 --locked) and
# its test Chromium's tint (https://dawn.googlesource.com/dawn, the tint command).
#
# Quiet and fast when everything is present. Otherwise installs the missing
# packages with apt-get (as root, or through passwordless sudo); when neither is
# possible it prints the command to run on stderr and exits 1.
set -euo pipefail

PACKAGES=(libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2 glslang-tools spirv-cross chromium nodejs fonts-dejavu-core)

missing_packages() {
    local pkg status
    for pkg in "${PACKAGES[@]}"; do
        status=$(dpkg-query -W -f='${db:Status-Status}' "$pkg" 2>/dev/null || true)
        if [[ "$status" != "installed" ]]; then
            printf '%s\n' "$pkg"
        fi
    done
}

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "system-deps: dpkg-query not found: this script expects Debian/Ubuntu; install the equivalents of: ${PACKAGES[*]}" >&2
    exit 1
fi

mapfile -t MISSING < <(missing_packages)
if [[ ${#MISSING[@]} -eq 0 ]]; then
    exit 0
fi

if [[ $(id -u) -eq 0 ]]; then
    SUDO=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO=(sudo -n)
else
    echo "system-deps: missing Debian packages: ${MISSING[*]}; install them as root with:" >&2
    echo "apt-get install -y ${MISSING[*]}" >&2
    exit 1
fi

# Wait for another apt/dpkg process (up to 5 minutes) rather than failing on the lock.
APT=("${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=300)

echo "system-deps: installing ${MISSING[*]}" >&2
# Fresh containers often ship without package lists: fetch them first then.
if ! compgen -G '/var/lib/apt/lists/*_Packages*' >/dev/null; then
    "${APT[@]}" update || true
fi
if ! "${APT[@]}" install -y --no-install-recommends "${MISSING[@]}"; then
    echo "system-deps: install failed; refreshing the package lists and retrying" >&2
    if ! { "${APT[@]}" update && "${APT[@]}" install -y --no-install-recommends "${MISSING[@]}"; }; then
        echo "system-deps: could not install ${MISSING[*]}; install them with:" >&2
        echo "apt-get install -y ${MISSING[*]}" >&2
        exit 1
    fi
fi

mapfile -t STILL < <(missing_packages)
if [[ ${#STILL[@]} -ne 0 ]]; then
    echo "system-deps: still missing after apt-get: ${STILL[*]}; install them with:" >&2
    echo "apt-get install -y ${STILL[*]}" >&2
    exit 1
fi
