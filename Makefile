# fdsusp: set-up and the two commands of the README.
#   make demo   start-up shear demo (demos/startup_shear.py)
#   make test   the test suite, serial and under mpirun -n 2 (make test-serial, make test-mpi)
#   make paraview  ParaView and xvfb (optional: the test that opens the output in pvpython)
# Both first make sure of the Debian packages (apt) and of the venv in .venv (made from
# /usr/bin/python3 --system-site-packages, fdsusp installed editable); when all is there this
# costs a second. Run as root or through sudo.

PYTHON   := /usr/bin/python3
VENV     := .venv
VPY      := $(VENV)/bin/python
NP       ?= 2
# libegl1 + libgl1-mesa-dri: headless (EGL, Mesa software) rendering for pyvista/VTK;
# python3-docutils: the tests read the demos' pages through the docs' extension
APT_PKGS := python3-dolfinx-real python3-dolfinx python3-pytest python3-matplotlib python3-tqdm \
            python3-scipy python3-venv python3-pip python3-setuptools openmpi-bin gcc python3-dev \
            libegl1 libgl1-mesa-dri libopenblas0 python3-docutils
# from PyPI into the venv (pyvista pulls vtk), as in pyproject.toml; a constraint file keeps
# Debian's numpy, scipy, matplotlib and pillow (what dolfinx and petsc4py are built against)
PIP_PKGS := "pyvista>=0.43" "imageio>=2.28" "imageio-ffmpeg>=0.4.8"
DEB_PINS := numpy scipy matplotlib pillow
MPIRUN   := mpirun -n $(NP) --oversubscribe
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
# ranks that wait give the core away (CI runs two suites at once)
export OMPI_MCA_mpi_yield_when_idle := 1
export PYTHONUNBUFFERED := 1

.PHONY: demo test test-serial test-mpi setup apt paraview _apt lint benchmark clean

demo: setup
	$(VPY) demos/startup_shear.py $(ARGS)

# the whole suite serially (the 30 slowest tests listed), then under mpirun the tests marked
# mpi: those with something to show on several ranks (numbering, assembly, solves, files)
test: test-serial test-mpi

test-serial: setup
	$(VPY) -m pytest -q --durations=30 tests $(ARGS)

# MPI_LOCK=FILE: the MPI pass waits for flock on FILE (CI runs two suites at once, and two
# MPI passes together would put four ranks on two cores)
test-mpi: setup
	$(if $(MPI_LOCK),mkdir -p $(dir $(MPI_LOCK)) && flock $(MPI_LOCK)) $(MPIRUN) $(VPY) -m pytest -q --color=no -m "mpi and not serial" tests $(ARGS)

setup: apt $(VENV)/.ready

# ParaView and a virtual screen, for the test that opens the output in pvpython (optional)
PV_PKGS  := paraview python3-paraview xvfb xauth

apt:
	@$(MAKE) --no-print-directory _apt PKGS="$(APT_PKGS)"

paraview:
	@$(MAKE) --no-print-directory _apt PKGS="$(PV_PKGS)"

_apt:
	@missing=$$(for p in $(PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null \
	    | grep -q "install ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:" $$missing; \
	  SUDO=; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

$(VENV)/.ready: pyproject.toml
	test -x $(VPY) || $(PYTHON) -m venv --system-site-packages $(VENV)
	$(PYTHON) -c 'import sys, importlib.metadata as m; \
	  print(*(f"{d}=={m.version(d)}" for d in sys.argv[1:]), sep="\n")' $(DEB_PINS) \
	  > $(VENV)/debian-pins.txt
	$(VPY) -m pip install -q -c $(VENV)/debian-pins.txt $(PIP_PKGS)
	$(VPY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $@

lint: setup
	$(VPY) -m ruff --version >/dev/null 2>&1 && $(VPY) -m mypy --version >/dev/null 2>&1 \
	  || $(VPY) -m pip install -q ruff mypy
	$(VPY) -m ruff check fdsusp forms demos tests benchmarks docs/scripts docs/_ext docs/conf.py
	$(VPY) -m mypy

# the factor-once solver against the direct one, serial and then under mpirun -n $(NP)
benchmark: setup
	$(VPY) benchmarks/steps.py $(ARGS)
	$(MPIRUN) $(VPY) benchmarks/steps.py $(ARGS)

clean:
	rm -rf $(VENV) results *.egg-info

# the documentation site (docs/, Debian's Sphinx, MyST and furo) with warnings as errors and
# nitpicky references, then a look at it in headless Chromium (docs/scripts/check_site.py)
DOC_PKGS := python3-sphinx python3-myst-parser furo chromium

.PHONY: docs
docs: setup
	@$(MAKE) --no-print-directory _apt PKGS="$(DOC_PKGS)"
	$(VPY) -m sphinx -b html -n -W --keep-going -q -E docs docs/_build/html
	$(VPY) docs/scripts/check_site.py docs/_build/html demos/single_particle.html
