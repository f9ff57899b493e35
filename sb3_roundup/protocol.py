"""The evaluation protocol: which episodes each seed plays, and what each set is for.

Every episode the project plays is seeded, and each range of seeds has one role:

* **Training**: a run with seed ``s`` trains on arenas seeded ``s + k`` (``s`` is small: 0, 1, 2, ...).
* **Validation** (:data:`VALIDATION_SEED` + k): the training-time evaluations, and every choice
  made after training: checkpoints, averaging windows, views, recipes, the seed to ship. It may
  be played as often as wanted.
* **Test** (:data:`TEST_SEED` + k): scored once per finished recipe, every one of its seeds, and
  the score written with the commit it was scored at (``sb3_roundup.zoo`` keeps the record);
  nothing is chosen on it.

A recipe's figure is the mean over its seeds with a bootstrap interval over seeds (3 seeds or
more); a single model's (or a controller's) figure is its success over the episodes with a Wilson
interval. Earlier releases scored a "held-out" set seeded :data:`LEGACY_HELDOUT_SEED` + k on which
recipes and seeds were also chosen, and model cards on :data:`LEGACY_CARD_SEED` + k: their records
are validation numbers now, never test numbers.
"""

from __future__ import annotations

#: Validation episode k is seeded VALIDATION_SEED + k (the training-time evaluations are its first episodes).
VALIDATION_SEED = 1_000_000
#: Test episode k is seeded TEST_SEED + k.
TEST_SEED = 5_000_000
#: Test episodes per trained seed (and for a controller).
TEST_EPISODES = 500
#: Fewest seeds for a recipe's figure with an interval over seeds.
MIN_SEEDS = 3
#: The "held-out" set of earlier releases (``compare`` before the protocol): validation now.
LEGACY_HELDOUT_SEED = 2_000_000
#: The model cards' episodes of earlier releases: validation now.
LEGACY_CARD_SEED = 3_000_000

#: The seed sets by name, as the command line writes them (``--split``).
SPLITS = {"validation": VALIDATION_SEED, "test": TEST_SEED}


def split_seed(split: str) -> int:
    """The first episode seed of ``split`` (``"validation"`` or ``"test"``); anything else is a ``ValueError``."""
    try:
        return SPLITS[split]
    except KeyError:
        raise ValueError(f"unknown split {split!r}; allowed: {sorted(SPLITS)}") from None
