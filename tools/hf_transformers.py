"""Runs Hugging Face transformers' own model code (modeling_wavlm.py, modeling_clip.py) without
installing transformers, whose import chain needs huggingface_hub and tokenizers (not packaged
by Debian 12).

    import hf_transformers
    tf = hf_transformers.load(SRC, ["wavlm", "clip"])   # SRC: a checkout's src/ folder
    model = tf.wavlm.WavLMModel(tf.wavlm.WavLMConfig(**cfg))

The model, configuration and activation files are executed as written: every layer, init and
forward is transformers'. Only the package plumbing they import is replaced here:
PretrainedConfig (keeps its kwargs, the output flags' defaults), PreTrainedModel (nn.Module
whose post_init applies the model's _init_weights, as transformers' init_weights does),
ModelOutput (an ordered dict with attribute access and integer indexing), logging, the
docstring decorators and deepspeed (off). `import torch_mlu`, which the mirror we used adds
(see the callers), is satisfied by an empty module.

The callers name the checkout and commit they used; the goldens are written from it.
"""
import collections
import importlib.util
import logging as _logging
import pathlib
import sys
import types

import torch
from torch import nn

PKG = "transformers"


class PretrainedConfig:
    def __init__(self, **kwargs):
        self.output_hidden_states = kwargs.pop("output_hidden_states", False)
        self.output_attentions = kwargs.pop("output_attentions", False)
        self.return_dict = kwargs.pop("return_dict", True)
        self.torchscript = False
        self.pruned_heads = {}
        self.use_bfloat16 = False
        self._attn_implementation = "eager"
        for k, v in kwargs.items():
            setattr(self, k, v)

    @property
    def use_return_dict(self):
        return self.return_dict


class PreTrainedModel(nn.Module):
    config_class = None
    base_model_prefix = ""
    main_input_name = "input_ids"

    def __init__(self, config, *args, **kwargs):
        super().__init__()
        self.config = config

    def post_init(self):
        self.apply(self._init_weights)

    def init_weights(self):
        self.post_init()

    def _init_weights(self, module):
        pass


class ModelOutput(collections.OrderedDict):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **{k: v for k, v in kwargs.items() if v is not None})

    def __getattr__(self, name):
        return self.get(name)

    def __getitem__(self, k):
        return list(self.values())[k] if isinstance(k, int) else super().__getitem__(k)

    def to_tuple(self):
        return tuple(self.values())


def _model_output(name):
    return type(name, (ModelOutput,), {})


def _identity_decorator(*args, **kwargs):
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return args[0]
    return lambda f: f


def _module(name, **attrs):
    m = types.ModuleType(name)
    m.__dict__.update(attrs)
    m.__path__ = []  # a package, so submodules can be imported below it
    sys.modules[name] = m
    return m


class _AnyName(types.ModuleType):
    """A module whose every missing attribute is a ModelOutput subclass or a no-op decorator."""

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return _model_output(name) if name[0].isupper() else _identity_decorator


def _install_stubs():
    if PKG in sys.modules:
        return
    root = _module(PKG)
    logging_mod = types.SimpleNamespace(get_logger=_logging.getLogger)
    utils = _AnyName(PKG + ".utils")
    utils.__path__ = []
    utils.logging = logging_mod
    utils.ModelOutput = ModelOutput
    utils.is_peft_available = lambda: False
    utils.is_torch_available = lambda: True
    sys.modules[PKG + ".utils"] = utils
    outputs = _AnyName(PKG + ".modeling_outputs")
    sys.modules[PKG + ".modeling_outputs"] = outputs
    _module(PKG + ".configuration_utils", PretrainedConfig=PretrainedConfig)
    _module(PKG + ".modeling_utils", PreTrainedModel=PreTrainedModel)
    _module(PKG + ".pytorch_utils",
            torch_int_div=lambda a, b: torch.div(a, b, rounding_mode="floor"))
    off = lambda *a, **k: False  # noqa: E731
    _module(PKG + ".deepspeed", is_deepspeed_zero3_enabled=off)
    _module(PKG + ".integrations")
    _module(PKG + ".integrations.deepspeed", is_deepspeed_zero3_enabled=off)
    _module(PKG + ".integrations.fsdp", is_fsdp_managed_module=off)
    _module(PKG + ".onnx", OnnxConfig=object)
    _module("torch_mlu")
    _module(PKG + ".models")
    root.utils = utils


def _exec(src, dotted):
    path = pathlib.Path(src) / PKG / (dotted.replace(".", "/") + ".py")
    spec = importlib.util.spec_from_file_location(f"{PKG}.{dotted}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def load(src, models):
    """Executes src/transformers/activations.py and models/<m>/{configuration,modeling}_<m>.py."""
    _install_stubs()
    _exec(src, "activations")
    ns = types.SimpleNamespace()
    for m in models:
        _module(f"{PKG}.models.{m}")
        _exec(src, f"models.{m}.configuration_{m}")
        setattr(ns, m, _exec(src, f"models.{m}.modeling_{m}"))
        for k, v in vars(sys.modules[f"{PKG}.models.{m}.configuration_{m}"]).items():
            if k.endswith("Config"):
                setattr(getattr(ns, m), k, v)
    return ns
