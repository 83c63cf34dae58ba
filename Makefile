# lightsim: two commands on a fresh Debian/Ubuntu machine with Python 3.11.
#   make demo   renders the bundled camerino by day and by night into out/demo/
#   make test   runs the whole test suite
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.lightsim-installed
DEMO_OUT ?= out/demo
# Each view renders until its view noise reaches DEMO_NOISE or DEMO_BUDGET runs out.
DEMO_NOISE ?= 4%
DEMO_BUDGET ?= 80s
DEMO_RESOLUTION ?= 360x240
# The visitor's view from the room's corner: portrait, window, sun on the floor, candles.
DEMO_CAMERA ?= /Camerino/Cameras/Room

.PHONY: bootstrap demo test benchmark clean

bootstrap: $(STAMP)

$(STAMP): pyproject.toml .ci/bootstrap-system
	@bash .ci/bootstrap-system
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	npm install --silent --no-audit --no-fund --prefix $(VENV)/node gltf-validator@2.0.0-dev.3.10
	@test -x $(VENV)/blender/bin/python || $(PYTHON) -m venv $(VENV)/blender
	$(VENV)/blender/bin/python -m pip install --quiet bpy==4.2.23
	@touch $(STAMP)

demo: bootstrap
	$(BIN)/lightsim doctor
	$(BIN)/lightsim render scenes/camerino.usda --out $(DEMO_OUT) --variant lighting=day \
		--camera $(DEMO_CAMERA) --noise $(DEMO_NOISE) --time-budget $(DEMO_BUDGET) \
		--resolution $(DEMO_RESOLUTION) --force
	$(BIN)/lightsim render scenes/camerino.usda --out $(DEMO_OUT) --variant lighting=night_candles \
		--camera $(DEMO_CAMERA) --noise $(DEMO_NOISE) --time-budget $(DEMO_BUDGET) \
		--resolution $(DEMO_RESOLUTION) --force
	$(BIN)/lightsim tonemap $(DEMO_OUT)/camerino__lighting-day.exr \
		--out $(DEMO_OUT)/visitor_day.png
	$(BIN)/lightsim tonemap $(DEMO_OUT)/camerino__lighting-night_candles.exr \
		--out $(DEMO_OUT)/visitor_night_candles.png
	$(BIN)/lightsim compare $(DEMO_OUT)/camerino__lighting-day.exr \
		$(DEMO_OUT)/camerino__lighting-night_candles.exr --labels day night_candles \
		--out $(DEMO_OUT) --force
	@echo "demo outputs in $(DEMO_OUT)/:" && ls -1 $(DEMO_OUT)
	@echo "open $(DEMO_OUT)/index.html to compare day and night as a visitor saw them"

test: bootstrap
	$(BIN)/python -m pytest -q

benchmark: bootstrap
	$(BIN)/python benchmarks/render.py
	$(BIN)/python benchmarks/integration.py
	$(BIN)/python benchmarks/ps.py
	$(BIN)/python benchmarks/characterisation.py

clean:
	rm -rf out .pytest_cache
