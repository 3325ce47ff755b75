# usflow: `make demo` (set-up + main job on the embedded phantom) and `make test` (set-up + tests).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test install bench uraft clean-venv

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.14.1 torchvision==0.29.1
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(PY) train.py experiment=demo
	$(PY) eval.py

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) bench/bench_sim.py

# U-RAFT from nothing (docs/registration.md): synthetic-warp pre-training, unsupervised fine-tuning,
# then the registration table with the result. Never writes into an existing URAFT_DIR.
URAFT_DIR ?= outputs/uraft_synthinit
URAFT_LOSS ?= us
uraft: $(STAMP)
	@test ! -e $(URAFT_DIR) || { echo "$(URAFT_DIR) exists: move it away or set URAFT_DIR=<new folder>"; exit 1; }
	$(PY) train.py experiment=uraft_pretrain test=false paths.output_dir=$(URAFT_DIR)/pretrain
	$(PY) train.py experiment=uraft_finetune loss=$(URAFT_LOSS) paths.output_dir=$(URAFT_DIR)/finetune \
		model.net.pretrained=$(URAFT_DIR)/pretrain/checkpoints/last.ckpt
	$(PY) eval.py paths.output_dir=$(URAFT_DIR)/eval \
		"ckpt_path=[$(URAFT_DIR)/pretrain/checkpoints/last.ckpt,$(URAFT_DIR)/finetune/checkpoints/last.ckpt]"

clean-venv:
	rm -rf $(VENV)
