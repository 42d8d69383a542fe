# holocrack: every target creates .venv from environment-pip.txt when it is missing or
# older than that file (the stamp .venv/.stamp records the last install).
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.stamp
PROFILE ?= paper
FRESH  ?= 0
# JOBS: notebooks executing at once (which waits for which: holocrack/companion/figures/__init__.py NEEDS)
JOBS   ?= 2
# SCHEDULER=tcp://host:8786: compute the missing runs on that Dask cluster (HOLOCRACK_SCHEDULER)
SCHEDULER ?=
export OMP_NUM_THREADS ?= 1

.PHONY: test figures book lab reference bench lint clean

$(STAMP): environment-pip.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment-pip.txt
	$(PY) -c 'import site, sys; open(site.getsitepackages()[0] + "/holocrack-dev.pth", "w").write(sys.argv[1] + "\n")' $(CURDIR)
	touch $(STAMP)

test: lint  ## run the test suite (after lint)
	$(PY) -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder --durations=15 tests

bench: $(STAMP)  ## print the timing tables
	$(PY) -m holocrack bench

reference: $(STAMP)  ## regenerate the shipped reference FE data (experiments I-III, cases, several cracks, specimens)
	$(PY) -m holocrack reference

figures: $(STAMP)  ## execute every notebook (PROFILE=paper|quick; FRESH=1 recomputes every run; JOBS=2; SCHEDULER=tcp://host:8786)
	$(if $(SCHEDULER),HOLOCRACK_SCHEDULER=$(SCHEDULER)) $(PY) -m holocrack.companion --profile $(PROFILE) --out book/results --jobs $(JOBS) $(if $(filter 1,$(FRESH)),--fresh)

book: $(STAMP)  ## build the HTML book from the executed notebooks (executes them when missing)
	@test -f book/results/differences.ipynb || $(MAKE) figures
	$(VENV)/bin/jupyter-book build book --warningiserror --keep-going
	@echo "book: $(CURDIR)/book/_build/html/index.html"

lab: $(STAMP)  ## JupyterLab on the notebooks
	$(VENV)/bin/jupyter lab notebooks

lint: $(STAMP)  ## ruff check of the module, the tests and the notebooks
	$(PY) -m ruff check holocrack tests notebooks

clean:
	rm -rf book/_build .pytest_cache
	rm -rf book/results figures results/quick
