# lightsim: two commands on a fresh Debian/Ubuntu machine with Python 3.11.
#   make demo   renders the bundled camerino by day and by night into out/demo/
#   make test   runs the whole test suite
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.lightsim-installed
TEST_TOOLS := $(VENV)/.lightsim-test-tools
DEMO_OUT ?= out/demo
# Each view renders until its view noise reaches DEMO_NOISE or DEMO_BUDGET runs out.
DEMO_NOISE ?= 4%
DEMO_BUDGET ?= 65s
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
	# the real-time viewer's three.js and the bundler that makes it open from the file system
	npm install --silent --no-audit --no-fund --prefix $(VENV)/node three@0.187.0 esbuild@0.25.12
	@touch $(STAMP)

# What only the tests need: pyvista (the preview's 3-D view, optional at run time), the Khronos
# glTF validator (npm) and Blender (the bpy wheel, in its own venv), which open the painting
# assets as other clients would.
$(TEST_TOOLS): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,preview]"
	npm install --silent --no-audit --no-fund --prefix $(VENV)/node gltf-validator@2.0.0-dev.3.10
	@test -x $(VENV)/blender/bin/python || $(PYTHON) -m venv $(VENV)/blender
	$(VENV)/blender/bin/python -m pip install --quiet bpy==4.2.23
	@touch $(TEST_TOOLS)

demo: bootstrap
	$(BIN)/lightsim doctor
	$(BIN)/lightsim render scenes/camerino.usda --out $(DEMO_OUT) --variant lighting=day \
		--camera $(DEMO_CAMERA) --noise $(DEMO_NOISE) --time-budget $(DEMO_BUDGET) \
		--resolution $(DEMO_RESOLUTION) --force
	$(BIN)/lightsim render scenes/camerino.usda --out $(DEMO_OUT) --variant lighting=night_candles \
		--camera $(DEMO_CAMERA) --noise $(DEMO_NOISE) --time-budget $(DEMO_BUDGET) \
		--resolution $(DEMO_RESOLUTION) --force
	$(BIN)/lightsim tonemap $(DEMO_OUT)/camerino__lighting-day.exr \
		--out $(DEMO_OUT)/visitor_day.png --force
	$(BIN)/lightsim tonemap $(DEMO_OUT)/camerino__lighting-night_candles.exr \
		--out $(DEMO_OUT)/visitor_night_candles.png --force
	$(BIN)/lightsim compare $(DEMO_OUT)/camerino__lighting-day.exr \
		$(DEMO_OUT)/camerino__lighting-night_candles.exr --labels day night_candles \
		--out $(DEMO_OUT) --force
	# The capture chain: a varnished synthetic panel's photographs to the painting on the wall.
	$(BIN)/lightsim capture synthesize --out $(DEMO_OUT)/capture/session --alpha 0.25 --force
	$(BIN)/lightsim capture run $(DEMO_OUT)/capture/session/session.yaml \
		--out $(DEMO_OUT)/capture/scene/assets/panel
	$(BIN)/lightsim scene build --out $(DEMO_OUT)/capture/scene/camerino_panel.usda \
		--asset Alfonso=./assets/panel/asset/painting.usda --force
	$(BIN)/lightsim render $(DEMO_OUT)/capture/scene/camerino_panel.usda --out $(DEMO_OUT) \
		--variant lighting=night_candles --camera /Camerino/Cameras/PaintingDetail \
		--time-budget 20s --resolution 240x160 --force
	$(BIN)/lightsim tonemap $(DEMO_OUT)/camerino_panel__lighting-night_candles.exr \
		--out $(DEMO_OUT)/visitor_panel_night_candles.png --force
	# The real-time viewer of the same room by day and by candlelight (a light bake of 32 rays a
	# vertex for time; lightsim view's default is 128), with plaster walls: it shows the corami as
	# metals lit by the bake's first moments, its median luminance 1.29x the path tracer's (README).
	$(BIN)/lightsim view scenes/camerino.usda --out $(DEMO_OUT)/viewer --camera $(DEMO_CAMERA) \
		--hypothesis day --hypothesis night_candles --variant walls=plaster --bake-spp 32 --force
	@echo "demo outputs in $(DEMO_OUT)/:" && ls -1 $(DEMO_OUT)
	@echo "open $(DEMO_OUT)/index.html to compare day and night as a visitor saw them;"
	@echo "$(DEMO_OUT)/capture/scene/assets/panel/preview/sheet.png and"
	@echo "$(DEMO_OUT)/visitor_panel_night_candles.png show a captured panel in Alfonso's frame;"
	@echo "$(DEMO_OUT)/viewer/index.html walks through the room in real time"

test: bootstrap $(TEST_TOOLS)
	$(BIN)/python -m pytest -q

benchmark: bootstrap
	$(BIN)/python benchmarks/render.py
	$(BIN)/python benchmarks/integration.py
	$(BIN)/python benchmarks/ps.py
	$(BIN)/python benchmarks/characterisation.py
	$(BIN)/python benchmarks/align.py
	$(BIN)/python benchmarks/mosaic.py

clean:
	rm -rf out .pytest_cache
