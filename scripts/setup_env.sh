# shellcheck shell=bash
# Shared setup of ./scripts/fly and ./scripts/test: source it, don't run it.
#
# - creates .venv in the checkout (python3 -m venv) unless it exists;
# - installs the pinned requirements.txt and the package itself (editable) into it, skipped
#   when .venv/.liepc-stamp matches the hash of requirements.txt, setup.py, setup.cfg, this
#   file and the list of top-level packages (delete .venv/.liepc-stamp, or set
#   LIEPC_REINSTALL=1, to force a reinstall);
# - puts .venv/bin first on PATH;
# - keeps DDS on loopback: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless set;
# - makes get_package_share_directory('liepc_guidance') return a share folder whose
#   package.xml and config/ are symlinks into the checkout (edits are live), by putting the
#   prefix .venv/liepc_overlay first on AMENT_PREFIX_PATH, followed by .venv itself (the
#   ROS wheels' ament index).
#
# Variables: LIEPC_PYTHON (interpreter used to create .venv; default python3.11 if present,
# else python3), LIEPC_REINSTALL=1 (force pip).

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
    echo "setup_env.sh must be sourced, not executed" >&2
    exit 2
fi

LIEPC_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
LIEPC_VENV="$LIEPC_ROOT/.venv"
export LIEPC_ROOT LIEPC_VENV

liepc_log() { printf '==> %s\n' "$*"; }
liepc_die() { printf 'error: %s\n' "$*" >&2; exit 1; }

liepc_pick_python() {
    if [[ -n "${LIEPC_PYTHON:-}" ]]; then
        printf '%s' "$LIEPC_PYTHON"
    elif command -v python3.11 >/dev/null 2>&1; then
        printf 'python3.11'
    else
        printf 'python3'
    fi
}

liepc_stamp() {
    {
        "$LIEPC_VENV/bin/python" -c 'import sys; print(sys.version)'
        cat "$LIEPC_ROOT/requirements.txt" "$LIEPC_ROOT/setup.py" "$LIEPC_ROOT/setup.cfg" \
            "$LIEPC_ROOT/scripts/setup_env.sh"
        # The editable install maps each top-level package when it is made: a new one
        # (a folder with __init__.py) needs a fresh install.
        (cd "$LIEPC_ROOT" && ls -d -- */__init__.py 2>/dev/null || true)
    } | sha256sum | cut -d' ' -f1
}

liepc_setup_venv() {
    local py
    if [[ ! -x "$LIEPC_VENV/bin/python" ]] || ! "$LIEPC_VENV/bin/python" -c '' 2>/dev/null; then
        py="$(liepc_pick_python)"
        command -v "$py" >/dev/null 2>&1 || liepc_die "$py not found; install Python 3.11"
        "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
            || liepc_die "$py is not Python 3.11 (the ROS 2 Jazzy wheels need 3.11); set LIEPC_PYTHON"
        liepc_log "creating virtual environment .venv ($("$py" --version 2>&1))"
        rm -rf "$LIEPC_VENV"
        "$py" -m venv "$LIEPC_VENV" || liepc_die "python3 -m venv failed (on Debian: apt-get install python3-venv)"
    else
        liepc_log "using virtual environment .venv ($("$LIEPC_VENV/bin/python" --version 2>&1))"
    fi

    local want have=""
    want="$(liepc_stamp)"
    [[ -f "$LIEPC_VENV/.liepc-stamp" ]] && have="$(cat "$LIEPC_VENV/.liepc-stamp")"
    if [[ "$want" == "$have" && "${LIEPC_REINSTALL:-0}" != 1 ]]; then
        liepc_log "requirements unchanged since last install: skipping pip"
    else
        rm -f "$LIEPC_VENV/.liepc-stamp"
        local pip=("$LIEPC_VENV/bin/python" -m pip --disable-pip-version-check --no-input)
        liepc_log "installing pinned requirements (requirements.txt)"
        "${pip[@]}" install --quiet --progress-bar off -r "$LIEPC_ROOT/requirements.txt"
        liepc_log "installing liepc_guidance (editable)"
        "${pip[@]}" install --quiet --progress-bar off --no-deps --no-build-isolation \
            -e "$LIEPC_ROOT"
        printf '%s\n' "$want" >"$LIEPC_VENV/.liepc-stamp"
    fi
}

liepc_setup_overlay() {
    # A prefix pip knows nothing about: pip never deletes through these symlinks.
    local overlay="$LIEPC_VENV/liepc_overlay"
    local index="$overlay/share/ament_index/resource_index/packages"
    local share="$overlay/share/liepc_guidance"
    mkdir -p "$index" "$share"
    ln -sfn "$LIEPC_ROOT/resource/liepc_guidance" "$index/liepc_guidance"
    ln -sfn "$LIEPC_ROOT/package.xml" "$share/package.xml"
    ln -sfn "$LIEPC_ROOT/config" "$share/config"
    LIEPC_AMENT_OVERLAY="$overlay"
    export LIEPC_AMENT_OVERLAY
}

liepc_setup_venv
liepc_setup_overlay

export VIRTUAL_ENV="$LIEPC_VENV"
export PATH="$LIEPC_VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$LIEPC_AMENT_OVERLAY:$LIEPC_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
liepc_log "ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE${ROS_DOMAIN_ID:+, ROS_DOMAIN_ID=$ROS_DOMAIN_ID}"
