"""``policy_kwargs`` strings read as data: rl-zoo's ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``
parsed with :mod:`ast`, never evaluated.

A hyperparameter file, a ``-params`` value and a run folder's ``args.yml`` may come from someone
else; ``eval`` of their text would run whatever it says (``th.os.system(...)``: torch exposes ``os``).
The grammar read here is::

    value := number | string | True | False | None | -number
           | [value, ...] | (value, ...) | {literal: value, ...}
           | dict(name=value, ...)                 (keyword arguments only)
           | NAME                                  (one of ALLOWED_NAMES, looked up, never evaluated)

Anything else (another call, an attribute outside the list, an operator, a comprehension) is a
one-line ``ValueError`` that names the token and lists the names allowed.
"""

from __future__ import annotations

import ast
from typing import Any

from torch import nn, optim

_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Mish", "SELU", "Identity")
_OPTIMIZERS = ("Adam", "AdamW", "SGD", "RMSprop")

#: The names a ``policy_kwargs`` string may use, as written (``nn.ReLU``, ``th.nn.ReLU``, ``th.optim.Adam``),
#: each resolved by look-up in this table.
ALLOWED_NAMES: dict[str, type] = {
    **{f"{prefix}{name}": getattr(nn, name) for prefix in ("nn.", "th.nn.", "torch.nn.") for name in _ACTIVATIONS},
    **{f"{prefix}{name}": getattr(optim, name) for prefix in ("th.optim.", "torch.optim.", "optim.") for name in _OPTIMIZERS},
}

_ALLOWED_SHORT = f"[th.]nn.{{{','.join(_ACTIVATIONS)}}} and th.optim.{{{','.join(_OPTIMIZERS)}}}"

#: The same classes by the text SB3 writes for them in a model zip's readable JSON (``str(cls)``).
CLASSES_BY_REPR: dict[str, type] = {str(cls): cls for cls in ALLOWED_NAMES.values()}


def parse_policy_kwargs(text: str) -> dict[str, Any]:
    """``text`` (``"dict(...)"`` or ``"{...}"``) as a dict, read by the grammar of the module docstring.

    :raises ValueError: naming the first token outside the grammar, or a text that is not a dict.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as err:
        raise ValueError(f"hyperparameter policy_kwargs={text!r} cannot be evaluated: {err.msg}") from None
    value = _Reader(text.strip()).read(tree.body)
    if not isinstance(value, dict):
        raise ValueError(f"hyperparameter policy_kwargs must be a dict or a 'dict(...)' string, got {text!r}")
    return value


class _Reader:
    """Turns the nodes of one parsed expression into values, refusing every node outside the grammar."""

    def __init__(self, source: str) -> None:
        self.source = source

    def refuse(self, node: ast.AST, why: str) -> ValueError:
        token = ast.get_source_segment(self.source, node) or type(node).__name__
        return ValueError(
            f"hyperparameter policy_kwargs: {token!r} is not allowed ({why}); it is read as data: literals, lists, "
            f"dict(key=value, ...) and the names {_ALLOWED_SHORT}"
        )

    def read(self, node: ast.AST) -> Any:
        if isinstance(node, ast.Constant) and (node.value is None or isinstance(node.value, (bool, int, float, str))):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            operand = self.read(node.operand)
            if isinstance(operand, bool) or not isinstance(operand, (int, float)):
                raise self.refuse(node, "a sign goes before a number only")
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.List):
            return [self.read(item) for item in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(self.read(item) for item in node.elts)
        if isinstance(node, ast.Dict):
            if any(key is None for key in node.keys):
                raise self.refuse(node, "no ** in a dict")
            keys = [self.read(key) for key in node.keys]  # type: ignore[arg-type]
            if not all(isinstance(key, (str, int, float, bool)) or key is None for key in keys):
                raise self.refuse(node, "dict keys are literals")
            return dict(zip(keys, (self.read(value) for value in node.values), strict=True))
        if isinstance(node, ast.Call):
            if not (isinstance(node.func, ast.Name) and node.func.id == "dict"):
                raise self.refuse(node.func, "the one call allowed is dict(...)")
            if node.args or any(keyword.arg is None for keyword in node.keywords):
                raise self.refuse(node, "dict(...) takes keyword arguments only")
            return {keyword.arg: self.read(keyword.value) for keyword in node.keywords}
        if isinstance(node, (ast.Name, ast.Attribute)):
            name = ast.unparse(node)
            if name in ALLOWED_NAMES:
                return ALLOWED_NAMES[name]
            raise self.refuse(node, "an unknown name")
        raise self.refuse(node, f"a {type(node).__name__} expression")
