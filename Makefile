# usflow: `make demo` (set-up + main job on the embedded phantom) and `make test` (set-up + tests).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
INSTALL_GIB := 7

.PHONY: demo test install bench uraft uraft-chain clean-venv

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@$(PY) -c 'import torch' 2>/dev/null || $(PY) -c "import shutil, sys; free = shutil.disk_usage('$(VENV)').free / 2**30; \
		sys.exit(0 if free >= $(INSTALL_GIB) else f'make: {free:.1f} GiB free on the disk holding $(VENV); installing torch there needs about $(INSTALL_GIB) GiB')"
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.14.1 torchvision==0.29.1
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(PY) train.py experiment=demo
	$(PY) eval.py "ckpt_path=[weights/uraft.pt,weights/uraft_dis_vr_chain.pt]"

# the suite in TEST_WORKERS processes (pytest-xdist; tests/conftest.py shares the cores among them)
TEST_WORKERS ?= 2
test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS)

bench: $(STAMP)
	$(PY) bench/bench_sim.py

# U-RAFT, the network alone, by the recipe of weights/uraft.pt (configs/recipes/uraft_warm.yaml,
# docs/registration.md; ~4 h 45 min on 2 CPU cores; URAFT_RECIPE=uraft_long: weights/uraft_long.pt's, ~3 h 20 min, without
# the warm-start stage; URAFT_RECIPE=uraft: the ~2 h 10 min one with 3000 pre-training steps): pre-training on
# generated textures, then fine-tuning on the phantom without ground truth (the loss and seed of weights/uraft.pt:
# fa_cyclic, seed 2; distillation of DIS, known-motion pairs), then more of it with warm-started known-motion pairs
# on frames resampled 1.5x; its weights file (with the recipe's test-time iterations), then that file's table.
# Rerunning after an interruption continues where it stopped; a finished URAFT_DIR (its uraft.pt) is never written
# into (if only the table failed: .venv/bin/python eval.py ckpt_path=URAFT_DIR/uraft.pt).
URAFT_DIR ?= outputs/uraft
URAFT_LOSS ?= fa_cyclic
URAFT_SEED ?= 2
URAFT_RECIPE ?= uraft_warm
uraft: $(STAMP)
	@test ! -e $(URAFT_DIR)/uraft.pt || { echo "$(URAFT_DIR)/uraft.pt exists: move it away or set URAFT_DIR=<new folder>"; exit 1; }
	$(PY) train.py model=uraft loss=$(URAFT_LOSS) seed=$(URAFT_SEED) recipe=$(URAFT_RECIPE) test=false paths.output_dir=$(URAFT_DIR)
	W=$$($(PY) -c "from usflow.cli.recipe import export_product, load_recipe, recipe_file; \
		print(export_product(load_recipe(recipe_file('$(URAFT_RECIPE)', 'configs')), '$(URAFT_DIR)', '$(URAFT_DIR)/uraft.pt', 'uraft'))") && \
	echo "weights: $$W" && $(PY) eval.py paths.output_dir=$(URAFT_DIR)/eval ckpt_path=$$W

# The pipeline uraft+dis+vr (~35 min on 2 CPU cores): a network trained unsupervised from scratch (loss us, 1200
# steps), a copy fine-tuned to correct DIS started from the network's smoothed flow (experiment=uraft_guided),
# the same once more guided by that pipeline with DIS at full resolution and a final variational refinement
# (experiment=uraft_chain), the table of the three, the weights. Never writes into an existing CHAIN_DIR.
CHAIN_DIR ?= outputs/uraft_chain
uraft-chain: $(STAMP)
	@test ! -e $(CHAIN_DIR) || { echo "$(CHAIN_DIR) exists: move it away or set CHAIN_DIR=<new folder>"; exit 1; }
	$(PY) train.py experiment=uraft_phantom loss=us trainer.max_steps=1200 trainer.val_check_interval=300 \
		test=false paths.output_dir=$(CHAIN_DIR)/us
	$(PY) train.py experiment=uraft_guided guide=$(CHAIN_DIR)/us/checkpoints/best.ckpt \
		test=false paths.output_dir=$(CHAIN_DIR)/guided
	$(PY) train.py experiment=uraft_chain guide=$(CHAIN_DIR)/guided/checkpoints/best.ckpt \
		test=false paths.output_dir=$(CHAIN_DIR)/chain
	$(PY) eval.py paths.output_dir=$(CHAIN_DIR)/eval "ckpt_path=[$(CHAIN_DIR)/us/checkpoints/best.ckpt,\
		$(CHAIN_DIR)/guided/checkpoints/best.ckpt,$(CHAIN_DIR)/chain/checkpoints/best.ckpt]"
	$(PY) -c "from usflow.registration import export_weights as e; \
		print('weights:', e('$(CHAIN_DIR)/chain/checkpoints/best.ckpt', '$(CHAIN_DIR)/uraft_dis_vr_chain.pt'))"

clean-venv:
	rm -rf $(VENV)
