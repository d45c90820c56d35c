# The experiment pipeline, run by `make experiments` from the top-level Makefile:
# published dataset -> onral-import -> onral-learn -> ...  Each step's target is the file it
# writes last, so make reruns only what changed and resumes after an interruption.
# Variables: DATA_DIR, OUT_DIR (see the Makefile), BIN (folder of the onral binaries), QUICK=1
# (a small CI run), THREADS (per run; use make -j2 for runs side by side), V=1 (make's recipe
# lines instead of one line per step and a progress line per run), EXECUTOR=slurm and the
# SLURM_* settings (each run a Slurm job; docs/experiments.md).
# Sections: 1. datasets, import and learn; 2. the Fig. 4 panel runs; 3. the Fig. 6 sweep;
# 4. aggregation, curve fits, figures and report; 5. timing.
DATA_DIR ?= data/datasets
OUT_DIR ?= out
BIN ?= build/bin
PIPELINES := $(patsubst %/,%,$(dir $(lastword $(MAKEFILE_LIST))))
comma := ,
space := $(subst ,, )
# V=1 shows the recipe lines; otherwise a step says one line ($(call say,...)), on a terminal
# (make sets MAKE_TERMOUT) over the progress bar.
Q := $(if $(filter 1,$(V)),,@)
ECHO := $(if $(MAKE_TERMOUT),printf '\r\033[K%s\n',echo)
say = @$(if $(filter 1,$(V)),:,$(ECHO)) "$(1)"

# ---------------------------------------------------------------------------------------------
# 1. Datasets, import and learn.
# Datasets whose published files are present in DATA_DIR.
DATASETS := $(foreach d,cy101 ispy32,$(if $(wildcard $(DATA_DIR)/$(d)/labels.csv $(DATA_DIR)/$(d)/cy101_labels.csv),$(d)))

# The synthetic dataset "synth" (generated recordings -> onral-extract), always run;
# pipelines/synth.mk appends it to DATASETS and defines its generate and extract rules.
# SYNTH=0 leaves it out (e.g. to time the published datasets alone).
ifneq ($(SYNTH),0)
-include $(PIPELINES)/synth.mk
endif

# Per-dataset learn settings, in their own file so that editing this one does not relearn.
include $(PIPELINES)/configs/learn.mk

.PHONY: experiments learn runs sweep figures fits report
# When this make started (seconds): the timing line of section 5.
EXPERIMENTS_START := $(shell date +%s)
.DELETE_ON_ERROR:
# No `.SECONDARY:` with no prerequisites: it makes every target secondary, and make then does
# not redo a missing run whose report is up to date (a deleted or interrupted run would be
# skipped; tests/pipeline/pipeline_cache_test.sh). Pattern-rule outputs are kept instead:
.PRECIOUS: $(OUT_DIR)/%/labels.csv $(OUT_DIR)/%/learn_complete $(OUT_DIR)/%/run_inputs.sha256

experiments: learn report
	@echo "experiments: done for: $(if $(DATASETS),$(EXP_DATASETS),no published dataset in $(DATA_DIR))$(if $(QUICK), (quick))"
	@$(RECORD_TIMING)

learn: $(foreach d,$(DATASETS),$(OUT_DIR)/$(d)/run_inputs.sha256)

# Import: labels.csv is written last, after features/ and costs.csv.
$(OUT_DIR)/%/labels.csv: $(BIN)/onral-import
	@mkdir -p $(OUT_DIR)
	$(call say,import: $*)
	$(Q)$(BIN)/onral-import $* --source $(DATA_DIR)/$* --out $(OUT_DIR)/$* 2> $(OUT_DIR)/$*.import.log || { cat $(OUT_DIR)/$*.import.log >&2; exit 1; }
	@tail -n 1 $(OUT_DIR)/$*.import.log

# $(1) dataset: (re)writes its run_inputs.sha256 when the content of what a run reads changed.
RUN_INPUTS_STAMP = bash $(PIPELINES)/content_stamp.sh $(OUT_DIR)/$(1)/run_inputs.sha256 $(OUT_DIR)/$(1) attributes.txt labels.csv costs.csv features

# Learn: cross-validation, attribute selection, Theta, final models. onral-learn writes
# learn_complete last (and removes it first), so a killed learn is redone.
$(OUT_DIR)/%/learn_complete: $(OUT_DIR)/%/labels.csv $(BIN)/onral-learn $(PIPELINES)/configs/learn.mk
	$(call say,learn: $*)
	$(Q)$(BIN)/onral-learn run --dataset-dir $(OUT_DIR)/$* $(LEARN_ARGS_$*) > $(OUT_DIR)/$*/learn_summary.csv
	@cat $(OUT_DIR)/$*/learn_summary.csv
	@$(call RUN_INPUTS_STAMP,$*)

# What a run reads (the selected attributes, labels, costs, features; it retrains and computes
# its own Theta), by content: written by the learn recipe only when it changed, so a relearn
# that selects the same attributes from the same data (another dataset's LEARN_ARGS edited,
# onral-learn rebuilt) reruns no run. Make re-reads its time after the learn recipe. (After
# such a relearn `make -n` still lists the runs, which a real make then skips.)
# The stamp is brought up to date whenever the learn output is newer, also after a make killed
# between the two (it keeps its time when the content is the same).
$(OUT_DIR)/%/run_inputs.sha256: $(OUT_DIR)/%/learn_complete
	@QUIET=1 $(call RUN_INPUTS_STAMP,$*)

# ---------------------------------------------------------------------------------------------
# 2. The Fig. 4 panel runs (docs/experiments.md). One run = one (dataset, N, strategy,
# seed); its target is curve.csv, written last and atomically, so an interrupted run is simply
# rerun and `make -j2` runs independent runs side by side. A run depends on its config, the
# content of the dataset's run inputs and the binary: changing one config reruns only its runs.
# QUICK=1: one dataset, N = 1, 2 seeds, 3 batches, 200 test trials, under $(OUT_DIR)/quick.
# ITRS and ITRS (calibrated) take the alpha and beta chosen by the sweep (section 3) when the
# sweep runs (CY101 present); otherwise their config's.
ifdef QUICK
ROOT := $(OUT_DIR)/quick
EXP_DATASETS := $(firstword $(DATASETS))
STRATEGIES := random-legal itrs itrs-calibrated
SEEDS := 1 2
PANEL_NS := 1
RUN_ARGS := --set num_batches=3 --set num_test_trials=200
SWEEP_ALPHAS := 1 4
SWEEP_BETAS := 40
SWEEP_SEEDS := 1
VARIANT_PANELS :=
else
ROOT := $(OUT_DIR)
EXP_DATASETS := $(DATASETS)
STRATEGIES := random-legal random-legal-offline repeated-assembly itrs itrs-calibrated
SEEDS := 1 2 3 4 5 6 7 8 9 10
PANEL_NS := 1 2
RUN_ARGS :=
SWEEP_ALPHAS := 0 1 2 4 8
SWEEP_BETAS := 0 10 40 160 640
SWEEP_SEEDS := 1 2 3
# Protocol variants: CY101 with the paper's query pretraining (configs cy101_n<N>_query.json).
VARIANT_PANELS := $(if $(filter cy101,$(EXP_DATASETS)),cy101_n1_query cy101_n2_query)
VARIANT_SEEDS := 1 2 3 4 5
endif
THREADS ?= 1
PANELS := $(foreach d,$(EXP_DATASETS),$(foreach n,$(PANEL_NS),$(d)_n$(n)))
# The strategies whose alpha and beta come from the sweep's choice.
SHAPED_STRATEGIES := itrs itrs-calibrated
SWEEP_ROOT := $(ROOT)/sweep
CHOSEN_ARGS := $(if $(filter cy101,$(EXP_DATASETS)),$(SWEEP_ROOT)/chosen_args.txt)

# Where a run runs: EXECUTOR=local (here, make -jN side by side) or slurm (each run a Slurm job
# of one task with THREADS CPUs, through srun; make -jN jobs in flight). The SLURM_* settings
# become srun options; empty ones are left to the cluster's defaults.
EXECUTOR ?= local
$(if $(filter-out local slurm,$(EXECUTOR)),$(error EXECUTOR=$(EXECUTOR): expected local or slurm))
SLURM_PARTITION ?=
SLURM_ACCOUNT ?=
SLURM_TIME ?=
SLURM_LOG_DIR ?= $(ROOT)/slurm
SLURM_ARGS ?=
SRUN_ARGS = --cpus-per-task=$(THREADS) $(if $(SLURM_PARTITION),--partition=$(SLURM_PARTITION)) \
  $(if $(SLURM_ACCOUNT),--account=$(SLURM_ACCOUNT)) $(if $(SLURM_TIME),--time=$(SLURM_TIME)) $(SLURM_ARGS)
# Progress (pipelines/progress.py): this make's id, and the list of runs with their prerequisites
# (written below), to count the runs already done.
PROGRESS_DIR := $(ROOT)/.progress
PROGRESS_SESSION := $(EXPERIMENTS_START)-$(shell echo $$PPID)
RUN_STEP = bash $(PIPELINES)/run_step.sh --progress $(PROGRESS_DIR) --session $(PROGRESS_SESSION) \
  $(if $(filter slurm,$(EXECUTOR)),--executor slurm --slurm-log $(SLURM_LOG_DIR) --srun-args "$(strip $(SRUN_ARGS))")

# $(1) config name, $(2) dataset, $(3) strategy, $(4) seed, $(5) run folder, $(6) extra args,
# $(7) a file of extra args (a prerequisite: the sweep's choice), or empty, $(8) its label
define RUN_RULE
$(5)/curve.csv: $(PIPELINES)/configs/$(1).json $(OUT_DIR)/$(2)/run_inputs.sha256 $(BIN)/onral-experiment $(7)
	$(Q)$(RUN_STEP) --target $$@ --label '$(8)' -- $(BIN)/onral-experiment --config $(PIPELINES)/configs/$(1).json --dataset-dir $(OUT_DIR)/$(2) --set strategy=$(3) --seed $(4) --threads $(THREADS) $(RUN_ARGS) $(6) $(if $(7),$$$$(cat $(7))) --out $(5)
RUN_LIST += $(5)/curve.csv $(PIPELINES)/configs/$(1).json $(OUT_DIR)/$(2)/run_inputs.sha256 $(BIN)/onral-experiment $(7)$$(newline)
endef
define newline


endef
RUN_LIST :=
# $(1) panel, $(2) its seeds
define PANEL_RUNS
$(foreach st,$(STRATEGIES),$(foreach s,$(2),\
  $(eval $(call RUN_RULE,$(1),$(firstword $(subst _, ,$(1))),$(st),$(s),$(ROOT)/runs/$(1)/$(st)/seed$(s),,$(if $(filter $(st),$(SHAPED_STRATEGIES)),$(CHOSEN_ARGS)),$(1) $(st) seed $(s)))\
  $(eval RUN_CURVES += $(ROOT)/runs/$(1)/$(st)/seed$(s)/curve.csv)))
endef
RUN_CURVES :=
$(foreach p,$(PANELS),$(call PANEL_RUNS,$(p),$(SEEDS)))
$(foreach p,$(VARIANT_PANELS),$(call PANEL_RUNS,$(p),$(VARIANT_SEEDS)))
# Per-panel seeds for aggregate.py: "panel:1,2,3 ...".
PANEL_SEEDS := $(foreach p,$(PANELS),$(p):$(subst $(space),$(comma),$(strip $(SEEDS)))) \
               $(foreach p,$(VARIANT_PANELS),$(p):$(subst $(space),$(comma),$(strip $(VARIANT_SEEDS))))

runs: $(RUN_CURVES)

# ---------------------------------------------------------------------------------------------
# 3. Fig. 6: the alpha x beta sweep of ITRS on CY101, N = 1, and the choice of the panels' alpha
# and beta. Its own config (the panel config without alpha and beta, evaluated on validation
# objects: a seeded third of the training objects, never the test objects), so choosing the
# panels' alpha and beta does not rerun the sweep.
# The choice (pipelines/choose_alpha_beta.py): chosen.json (the target, every cell's value), then
# chosen_args.txt (`--set alpha=A --set beta=B`, read by the ITRS panel runs), rewritten only when
# the choice changed: a sweep rerun that chooses the same cell reruns no panel run (make re-reads
# its time after its recipe; `make -n` cannot know this and lists the ITRS runs). Its rule
# refreshes it from chosen.json when it is older (a make killed between the two writes).
SWEEP_CURVES :=
CHOSEN :=
ifneq ($(filter cy101,$(EXP_DATASETS)),)
$(foreach a,$(SWEEP_ALPHAS),$(foreach b,$(SWEEP_BETAS),$(foreach s,$(SWEEP_SEEDS),\
  $(eval $(call RUN_RULE,cy101_n1_sweep,cy101,itrs,$(s),$(SWEEP_ROOT)/a$(a)_b$(b)/seed$(s),--set alpha=$(a) --set beta=$(b),,sweep a$(a)_b$(b) seed $(s)))\
  $(eval SWEEP_CURVES += $(SWEEP_ROOT)/a$(a)_b$(b)/seed$(s)/curve.csv))))
CHOSEN := $(SWEEP_ROOT)/chosen.json

$(CHOSEN): $(SWEEP_CURVES) $(PIPELINES)/choose_alpha_beta.py
	$(Q)python3 $(PIPELINES)/choose_alpha_beta.py --sweep $(SWEEP_ROOT) --alphas "$(SWEEP_ALPHAS)" --betas "$(SWEEP_BETAS)" --seeds "$(SWEEP_SEEDS)" --out $@ --args $(CHOSEN_ARGS)
	@$(ECHO) "sweep: chosen $$(cat $(CHOSEN_ARGS))"

$(CHOSEN_ARGS): $(CHOSEN)
	@python3 $(PIPELINES)/choose_alpha_beta.py --args-from $< --args $@
endif

sweep: $(SWEEP_CURVES) $(CHOSEN)

# The list of runs for the progress lines, one line per run (curve.csv, then its prerequisites),
# rewritten at every make but a dry one (-n, -q, -t: they change no file).
MAKE_SHORT_FLAGS := $(firstword -$(MAKEFLAGS))
ifeq ($(findstring n,$(MAKE_SHORT_FLAGS))$(findstring q,$(MAKE_SHORT_FLAGS))$(findstring t,$(MAKE_SHORT_FLAGS)),)
$(shell mkdir -p $(PROGRESS_DIR))
$(file >$(PROGRESS_DIR)/runs.txt,$(RUN_LIST))
endif

# ---------------------------------------------------------------------------------------------
# 4. Aggregation (mean and 95% intervals), Ceres fits of the mean curves, gnuplot figures (PNG +
# SVG), report.
$(ROOT)/figures/summary.json: $(RUN_CURVES) $(SWEEP_CURVES) $(CHOSEN) $(PIPELINES)/aggregate.py
	$(call say,aggregate: $(ROOT)/figures)
	$(Q)python3 $(PIPELINES)/aggregate.py --root $(ROOT) --panels "$(PANELS) $(VARIANT_PANELS)" --panel-seeds "$(strip $(PANEL_SEEDS))" --strategies "$(STRATEGIES)" --sweep-alphas "$(if $(SWEEP_CURVES),$(SWEEP_ALPHAS))" --sweep-betas "$(SWEEP_BETAS)" --sweep-seeds "$(SWEEP_SEEDS)" $(if $(CHOSEN),--chosen $(CHOSEN)) --out $(ROOT)/figures

# mean_curves.csv is written by aggregate.py with summary.json.
$(ROOT)/figures/fits.csv: $(ROOT)/figures/summary.json $(BIN)/onral-curve-fit
	$(call say,fits: $@)
	$(Q)$(BIN)/onral-curve-fit --curves $(ROOT)/figures/mean_curves.csv --out $@

fits: $(ROOT)/figures/fits.csv

$(ROOT)/figures/done.txt: $(ROOT)/figures/summary.json $(wildcard $(PIPELINES)/*.gp) $(PIPELINES)/plot.sh
	$(call say,figures: $(ROOT)/figures)
	$(Q)bash $(PIPELINES)/plot.sh $(ROOT)/figures
	@date > $@

figures: $(ROOT)/figures/done.txt

$(ROOT)/report.md: $(ROOT)/figures/done.txt $(ROOT)/figures/fits.csv $(PIPELINES)/report.py $(foreach d,$(DATASETS),$(OUT_DIR)/$(d)/learn_complete)
	$(call say,report: $@)
	$(Q)python3 $(PIPELINES)/report.py --figures $(ROOT)/figures --out $@ --datasets-root $(OUT_DIR) --datasets "$(DATASETS)"

report: $(ROOT)/report.md

# ---------------------------------------------------------------------------------------------
# 5. Timing: when this make rebuilt the report, one line `finished,seconds,makeflags` is appended
# to $(ROOT)/timing.csv (the wall time of this make invocation; read by bench/experiment_bench).
define RECORD_TIMING
if [ -f $(ROOT)/report.md ] && [ $$(stat -c %Y $(ROOT)/report.md) -ge $(EXPERIMENTS_START) ]; then \
  [ -f $(ROOT)/timing.csv ] || echo "finished,seconds,makeflags" > $(ROOT)/timing.csv; \
  echo "$$(date -Iseconds),$$(( $$(date +%s) - $(EXPERIMENTS_START) )),$(subst $(comma),;,$(MAKEFLAGS))" >> $(ROOT)/timing.csv; \
  echo "experiments: $$(( $$(date +%s) - $(EXPERIMENTS_START) )) s (timing in $(ROOT)/timing.csv)"; fi
endef
