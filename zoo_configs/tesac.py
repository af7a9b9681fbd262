"""rl-zoo3 Python config for TE-SAC (``--conf-file zoo_configs/tesac.py`` or ``--conf-file zoo_configs.tesac``).

rl-zoo3 YAML files cannot name Python classes in ``policy_kwargs`` (``features_extractor_class`` must be the
class :class:`sb3_colregs.nn.extractor.TEFeaturesExtractor` itself), so TE-SAC is configured here. rl-zoo3
either imports this file as a module or ``exec``-s it (``.py`` path), so it must not rely on ``__file__``.

``hyperparams`` has one entry per env id of ``hyperparams/tesac.yml`` (plus ``default``), built exactly as
``python -m sb3_colregs.train --algo tesac`` builds its model (:func:`sb3_colregs.training.tesac_hyperparams`).
The preset is ``cpu`` unless ``SB3_COLREGS_ZOO_PRESET`` (or the launcher's ``--preset``) names another
(``paper``); to customise, copy this file and edit the dicts, or override scalars on the command line
(``-params batch_size:256``).
"""

from sb3_colregs.training import tesac_hyperparams

hyperparams = tesac_hyperparams()
