#!/bin/sh
# Print the path of a working CPython interpreter of version MAJOR.MINOR.
#
#   tools/find_python.sh MAJOR.MINOR PREFERRED_PATCH_VERSION [OVERRIDE]
#
# OVERRIDE (the Makefile passes $(PYTHON313) / $(PYTHON311)) is used alone when given.
# Otherwise, in order: pyenv's PREFERRED version, any other pyenv MAJOR.MINOR.*, then
# pythonMAJOR.MINOR (and python3) on PATH. Each candidate is run to check its version,
# so a pyenv shim that only works with PYENV_VERSION set is skipped rather than trusted.
set -u

want=$1
preferred=$2
override=${3:-}

works() {
    [ -n "$1" ] && "$1" -c "import sys; sys.exit(0 if '%d.%d' % sys.version_info[:2] == '$want' else 1)" \
        >/dev/null 2>&1
}

if [ -n "$override" ]; then
    if works "$override"; then
        echo "$override"
        exit 0
    fi
    echo "error: the interpreter given ($override) is not a working Python $want" >&2
    exit 1
fi

root=$(pyenv root 2>/dev/null) || root=
[ -n "$root" ] || root=${PYENV_ROOT:-$HOME/.pyenv}

for cand in "$root/versions/$preferred/bin/python$want" "$root"/versions/"$want".*/bin/python"$want" \
    "$(command -v "python$want" 2>/dev/null)" "$(command -v python3 2>/dev/null)"; do
    if works "$cand"; then
        echo "$cand"
        exit 0
    fi
done

cat >&2 <<EOF
error: no working Python $want found (looked in $root/versions/ and for python$want and python3 on PATH).
Install it, e.g. \`pyenv install $preferred\`, or name one: make PYTHON${want%%.*}${want#*.}=/path/to/python$want ...
EOF
exit 1
