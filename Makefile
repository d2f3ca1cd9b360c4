# Two entry points: `make demo` (main job on the built-in example) and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
OUT ?= out/demo

.PHONY: demo test clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(VENV)/bin/scmc-fab generate trinoid --half --scale 8 -o $(OUT)/trinoid.json
	$(VENV)/bin/scmc-fab check $(OUT)/trinoid.json --beam-height 0.12
	$(VENV)/bin/scmc-fab export $(OUT)/trinoid.json --out $(OUT)/fab
	$(VENV)/bin/scmc-fab nest $(OUT)/fab --out $(OUT)/nesting

test: $(STAMP)
	$(PY) -m pytest -q -n auto --dist worksteal

clean:
	rm -rf $(VENV) out
