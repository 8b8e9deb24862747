# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
WARM := $(VENV)/.warm

# pytest-xdist workers: the real-time lane takes one (its tests in one group, one at a
# time, mostly waiting on real time), the other lanes share the rest.
WORKERS ?= 3
FAST := not (realtime or soak or notebook or browser or slow)

.PHONY: demo test test-fast typecheck lint bench clean browser loopback-multicast notebooks docs

# Python writes the bytecode of each module it imports, once, as it does wherever nothing
# says otherwise. Where PYTHONDONTWRITEBYTECODE is set (as in many containers) no process
# writes a .pyc, and every one the suite starts (workers, notebook kernels, CLI runs, the
# runtime) would compile SciPy, matplotlib and the package from source again, about a
# second of CPU each. Compiling the whole venv at install instead took about 27 CPU-s for
# 2 GB, of which the suite imports under a third.
unexport PYTHONDONTWRITEBYTECODE

# constraints.txt holds the versions the suite last passed with (a lock of the test venv).
# uv installs them (a third of pip's time: it fetches and unpacks in parallel); pip is
# there too, for what users type.
$(STAMP): pyproject.toml setup.py constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -c constraints.txt uv
	$(BIN)/uv pip install --quiet --python $(BIN)/python -c constraints.txt -e '.[test]'
	touch $(STAMP)

# The caches the suite's processes read, filled once before they start, rather than by
# each of its first processes at once: two short simulations compile the numba kernels
# (the experiment's ballscrews, the models, the strategies) into numba's cache beside
# their sources (about 20 CPU-s, against about 65 on two cores), and a collection writes
# the bytecode of what the tests import and pytest's rewritten test modules (about 12
# CPU-s, against about 40 for three workers). Each is one thread, so they run side by
# side, and beside mypy under `make test`.
$(WARM): $(STAMP)
	$(BIN)/stewart-apc simulate experiment --duration-scale 0.005 --json > /dev/null & sim=$$!; \
	$(BIN)/pytest --collect-only -q -p no:cacheprovider > /dev/null & tests=$$!; \
	$(BIN)/stewart-apc simulate optimisation --model rigid --strategy qp --json > /dev/null \
	&& wait $$sim && wait $$tests
	touch $@

demo: $(STAMP)
	$(BIN)/stewart-apc demo --out out

# Headless Chromium for the browser tests of the 3D view (Debian packages; needs root).
browser:
	@test -x /usr/bin/chromedriver || { \
		export DEBIAN_FRONTEND=noninteractive; \
		apt-get update -q && apt-get install -y -q chromium chromium-driver; }

# The admin-scoped multicast groups 239.255.0.0/16 routed over the loopback interface: the
# CANopen tests across processes (python-can's udp_multicast bus) then join and send there,
# and nothing of theirs, not even an IGMP membership report, reaches another network.
# Needs root; without the route those tests are skipped and say why.
loopback-multicast:
	@ip route get 239.255.0.1 2>/dev/null | grep -q ' dev lo ' || { \
		ip link set lo multicast on && ip route add 239.255.0.0/16 dev lo; } || \
		echo "note: 239.255.0.0/16 is not routed over lo (needs root); the CANopen tests across processes are skipped"

# Every lane; what CI runs.
# mypy is one thread too: it runs beside the caches' filling.
test: $(STAMP) browser loopback-multicast
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	@$(MAKE) --no-print-directory -j 2 typecheck $(WARM)
	HYPOTHESIS_PROFILE=ci $(BIN)/pytest -q -n $(WORKERS) --dist loadgroup

# The edit loop: no real-time, soak, notebook, browser or slow tests. Work stealing: a
# worker that runs out of tests takes half of another's queue, so the two end together
# (with xdist's default up-front split one ended about 8 s before the other).
test-fast: $(WARM)
	$(BIN)/pytest -q -n 2 --dist worksteal -m "$(FAST)"

typecheck: $(STAMP)
	$(BIN)/mypy

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# JupyterLab on notebooks/, from the `notebooks` extra installed into the same venv.
$(VENV)/.notebooks: $(STAMP)
	$(BIN)/uv pip install --quiet --python $(BIN)/python -c constraints.txt -e '.[notebooks]'
	touch $@

# --allow-root only lifts Jupyter's refusal to run as root, as on these machines.
notebooks: $(VENV)/.notebooks
	$(BIN)/jupyter lab --notebook-dir=notebooks --allow-root

# The documentation site (docs/ and the API reference from the docstrings) into site/;
# any warning, such as a broken cross-reference, fails the build.
docs: $(STAMP)
	$(BIN)/python -m mkdocs build --strict

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) out site
