# The two commands that matter (see README): `make demo` and `make test`.
# Each installs the pinned native dependencies into .deps/ first (quick when done).
CARGO ?= cargo

.PHONY: setup demo test gpu
setup:
	@bash scripts/setup.sh

demo: setup
	$(CARGO) run --release -- paper --quick --out runs/paper

test: setup
	$(CARGO) fmt --all --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	# The configuration types and the EKF build without libtorch and CPython.
	$(CARGO) clippy -p vimu-model -p vimu-nav --no-default-features -- -D warnings
	$(CARGO) test --workspace

# The training/generation binary for a GPU node (README, "On a GPU machine"): its own
# workspace in gpu/, against libtorch 2.11 (.deps/gpu). Not part of demo or test.
gpu:
	@bash scripts/setup-gpu.sh
	cd gpu && $(CARGO) build --release --locked
