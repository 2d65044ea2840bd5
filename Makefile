# The two commands that matter (see README): `make demo` and `make test`.
# Each installs the pinned native dependencies into .deps/ first (quick when done).
CARGO ?= cargo

.PHONY: setup demo test
setup:
	@bash scripts/setup.sh

demo: setup
	$(CARGO) run --release -- paper --quick --out runs/paper

test: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	$(CARGO) test --workspace
