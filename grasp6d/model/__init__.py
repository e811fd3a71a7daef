"""The paper's mix-in CNN (`network`), its files (`files`), and how it is measured on a dataset
part (`measure`)."""

from .files import FORMAT, MODEL_FILE, default_model_path, load_model, model_path, save_model
from .network import ACTIVATIONS, MixinCNN, ModelConfig, conv_output_size, model_summary

__all__ = [
    "ACTIVATIONS",
    "FORMAT",
    "MODEL_FILE",
    "MixinCNN",
    "ModelConfig",
    "conv_output_size",
    "default_model_path",
    "load_model",
    "model_path",
    "model_summary",
    "save_model",
]
