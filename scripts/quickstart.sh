#!/usr/bin/env bash
# The README's first command: install what is needed, build roboqc and install it where a new
# shell finds it, then check the bundled sample dataset (12 LeRobot v2.1 episodes, 10 of them
# with one injected defect each).
# Exit code: roboqc's (1 here, because the sample has failing episodes on purpose).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi

# One release build, kept in ./target (or $CARGO_TARGET_DIR) so a second run is quick; cargo
# copies the binary into its bin folder (~/.cargo/bin).
cargo install --locked --path crates/app/roboqc --target-dir "${CARGO_TARGET_DIR:-target}"
bin_dir="${CARGO_INSTALL_ROOT:-${CARGO_HOME:-$HOME/.cargo}}/bin"
roboqc="$bin_dir/roboqc"

# ~/.cargo/bin is on PATH only where rustup's profile lines run; /usr/local/bin is on every
# shell's PATH on Debian. Link it there (the packages above needed root already), else into
# ~/.local/bin.
if $SUDO ln -sf "$roboqc" /usr/local/bin/roboqc 2>/dev/null; then
  echo "installed: /usr/local/bin/roboqc -> $roboqc" >&2
else
  mkdir -p "$HOME/.local/bin"
  ln -sf "$roboqc" "$HOME/.local/bin/roboqc"
  echo "installed: $HOME/.local/bin/roboqc -> $roboqc" >&2
  case ":$PATH:" in
    *":$HOME/.local/bin:"*) ;;
    *) echo "add it to your PATH: echo 'export PATH=\"\$HOME/.local/bin:\$PATH\"' >> ~/.bashrc" >&2 ;;
  esac
fi

# Shell completion (bash-completion loads it from here) and the man page, both generated from
# the command-line definitions.
completions="${XDG_DATA_HOME:-$HOME/.local/share}/bash-completion/completions"
mkdir -p "$completions"
"$roboqc" completions bash > "$completions/roboqc"
echo "installed: bash completion in $completions/roboqc (other shells: roboqc completions zsh|fish)" >&2
if $SUDO mkdir -p /usr/local/share/man/man1 2>/dev/null \
  && "$roboqc" man | $SUDO tee /usr/local/share/man/man1/roboqc.1 >/dev/null 2>&1; then
  echo "installed: man page (man roboqc)" >&2
fi
"$roboqc" --version >&2

echo >&2
echo "+ roboqc check examples/sample_lerobot" >&2
exec "$roboqc" check examples/sample_lerobot "$@"
