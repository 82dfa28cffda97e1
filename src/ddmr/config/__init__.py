"""Configuration: scenarios as validated data, the controller registry, overrides.

``load_scenario`` reads a built-in name, a TOML file or stdin (with ``--set`` style overrides)
into a validated ``Scenario``; ``ddmr.config.registry`` names controllers and takes plug-ins;
``ddmr.config.laws`` generates each law's validating model from its declaration.
"""

from ddmr.config.loader import (apply_overrides, builtin_description, builtin_names,
                                load_scenario, load_scenario_text, parse_override,
                                scenario_to_dict, scenario_to_toml)
from ddmr.config.numbers import validate_seed
from ddmr.config.schema import Scenario

__all__ = ["Scenario", "apply_overrides", "builtin_description", "builtin_names",
           "load_scenario", "load_scenario_text", "parse_override", "scenario_to_dict",
           "scenario_to_toml", "validate_seed"]
