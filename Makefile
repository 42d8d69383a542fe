# holocrack: every target creates .venv from environment-pip.txt when it is missing or
# older than that file (the stamp .venv/.stamp records the last install).
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.stamp
PROFILE ?= paper
FRESH  ?= 0
export OMP_NUM_THREADS ?= 1

.PHONY: test figures book lab reference bench lint clean

$(STAMP): environment-pip.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment-pip.txt
	$(PY) -c 'import site, sys; open(site.getsitepackages()[0] + "/holocrack-dev.pth", "w").write(sys.argv[1] + "\n")' $(CURDIR)
	touch $(STAMP)

test: $(STAMP)  ## run the test suite
	$(PY) -m ruff check holocrack tests
	$(PY) -m pytest -q tests

bench: $(STAMP)  ## print the timing tables
	$(PY) -m holocrack bench

reference: $(STAMP)  ## regenerate the shipped reference FE data of experiments I-III
	$(PY) -m holocrack reference

lint: $(STAMP)
	$(PY) -m ruff check holocrack tests

clean:
	rm -rf book/_build .pytest_cache
