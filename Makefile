# Entry points: `make demo` (the whole chain from a drawn boundary), `make demo-dome` (the
# built-in half trinoid dome) and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
SCMC := $(VENV)/bin/scmc-fab
STAMP := $(VENV)/.installed-stamp
OUT ?= out/demo
DOME_OUT ?= out/demo-dome

.PHONY: demo demo-dome test clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

# The 2 x 2 m window: its soap film at V = 1 m³, the S-CMC on it at 0.2 m cells fitted to the
# wire and cut at it. At that size the panes (up to 0.69 m) take 30 x 15 mm bars (the net's
# shortest edges between two connectors, 96 mm, refuse 50 x 25 mm) and a 60 x 30 mm edge beam;
# docs/examples.md says why not the 0.05 m cells of the whole-film tables.
demo: $(STAMP)
	mkdir -p $(OUT)
	$(SCMC) inflate examples/boundaries/window.json --volume 1 --edge-length 0.04 -o $(OUT)/film.ply
	$(SCMC) generate mesh $(OUT)/film.ply --edge-length 0.2 -o $(OUT)/window.json
	$(SCMC) check $(OUT)/window.json --beam-height 0.03
	$(SCMC) export $(OUT)/window.json --out $(OUT)/fab --beam-height 0.03 --beam-width 0.015 \
		--edge-beam-height 0.06 --edge-beam-width 0.03
	$(SCMC) nest $(OUT)/fab --out $(OUT)/nesting

demo-dome: $(STAMP)
	mkdir -p $(DOME_OUT)
	$(SCMC) generate trinoid --half --scale 8 -o $(DOME_OUT)/trinoid.json
	$(SCMC) check $(DOME_OUT)/trinoid.json --beam-height 0.12
	$(SCMC) export $(DOME_OUT)/trinoid.json --out $(DOME_OUT)/fab
	$(SCMC) nest $(DOME_OUT)/fab --out $(DOME_OUT)/nesting

test: $(STAMP)
	$(PY) -m pytest -q -n auto --dist worksteal

clean:
	rm -rf $(VENV) out
