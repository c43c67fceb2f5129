"""Which model a run flies: a tagged union of a shipped model, a model of your own given
as numbers, and a model file, resolved once into what the rest of the package reads.

(No `from __future__ import annotations`: Drake's yaml_load_typed reads the field types
at run time.)

In YAML the scenario's ``model`` is a shipped model's name (``model: paper``) or one of
``!ShippedModel {name: ...}``, ``!CustomModel {...}`` (the fields of
AerialManipulatorParameters) and ``!ModelFile {...}``.
"""

import copy
import typing
from dataclasses import dataclass
from pathlib import Path

from drake_aerial.model.model_file import JointLimit, LoadedModel, ModelFile, load_model_file
from drake_aerial.model.parameters import SHIPPED_MODELS, AerialManipulatorParameters
from drake_aerial.model.plant import ModelNames, shipped_model_url
from drake_aerial.validation import BadInputError


@dataclass
class ShippedModel:
    """A model shipped with the package (drake_aerial/models/NAME.sdf)."""
    # "paper" or "three_joint".
    name: str = "paper"


@dataclass
class CustomModel(AerialManipulatorParameters):
    """A model of your own given as numbers (the fields of AerialManipulatorParameters),
    parsed from generated SDFormat."""


#: What a scenario's ``model`` may be (a bare string names a shipped model).
ModelSpec = typing.Union[str, ShippedModel, CustomModel, ModelFile]


@dataclass(frozen=True)
class ResolvedModel:
    """A model resolved once: the true parameters (a model file's: its nearest model of
    the paper's class), the names of its parts in the plant, the chain's joint limits,
    the shipped model's URL and the checked model file."""
    parameters: AerialManipulatorParameters
    names: ModelNames
    joint_limits: tuple[JointLimit, ...]
    #: The shipped model's package:// URL (None: the plant is generated or parsed from
    #: ``loaded``).
    url: typing.Optional[str]
    #: The checked model file (None without one).
    loaded: typing.Optional[LoadedModel]
    #: How the run summary names the model.
    description: str


def resolve_model(spec) -> ResolvedModel:
    """The ResolvedModel of a ModelSpec; BadInputError naming the problem."""
    if isinstance(spec, str):
        spec = ShippedModel(name=spec)
    if isinstance(spec, ShippedModel):
        if spec.name not in SHIPPED_MODELS:
            raise BadInputError(f"model={spec.name!r} is not a shipped model "
                                f"({', '.join(sorted(SHIPPED_MODELS))})")
        parameters = SHIPPED_MODELS[spec.name]()
        return ResolvedModel(parameters=parameters, names=ModelNames.generated(parameters.n),
                             joint_limits=(), url=shipped_model_url(spec.name), loaded=None,
                             description=f"model {spec.name!r}")
    if isinstance(spec, AerialManipulatorParameters):
        parameters = copy.deepcopy(spec).validate()
        if type(parameters) is not AerialManipulatorParameters:
            parameters = AerialManipulatorParameters(**{
                name: getattr(parameters, name)
                for name in AerialManipulatorParameters.__dataclass_fields__})
        return ResolvedModel(parameters=parameters, names=ModelNames.generated(parameters.n),
                             joint_limits=(), url=None, loaded=None,
                             description="custom_model")
    if isinstance(spec, ModelFile):
        loaded = load_model_file(spec)
        return ResolvedModel(parameters=loaded.parameters, names=loaded.names,
                             joint_limits=loaded.joint_limits, url=None, loaded=loaded,
                             description=f"model_file {Path(spec.file).name!r}")
    raise BadInputError(f"model must be a shipped model's name, !ShippedModel, !CustomModel "
                        f"or !ModelFile, got {type(spec).__name__}")


__all__ = ["ShippedModel", "CustomModel", "ModelFile", "ModelSpec", "ResolvedModel",
           "resolve_model"]
