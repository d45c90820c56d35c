# Per-dataset arguments of onral-learn in `make experiments` (docs/learn.md: why these
# thresholds). The learn step of a dataset depends on this file.
LEARN_ARGS_cy101 := --min-positive 15 --min-negative 15
LEARN_ARGS_ispy32 := --min-positive 4 --min-negative 4
