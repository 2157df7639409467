"""The live playground behind ``python -m latent_controller.play``, one module per job:

- :mod:`~latent_controller.playground.keys`: the keys as a pure state machine (key -> goal state);
- :mod:`~latent_controller.playground.script`: timed key scripts (YAML), validated line by line;
- :mod:`~latent_controller.playground.muscles`: muscles coloured by activation;
- :mod:`~latent_controller.playground.session`: env + controller + key state, one step at a time;
- :mod:`~latent_controller.playground.window`: MuJoCo's passive viewer in real time;
- :mod:`~latent_controller.playground.record`: a key script played offscreen into an MP4.

Only ``keys`` and ``script`` are imported here: they need neither MuJoCo nor torch.
"""

from latent_controller.playground.keys import KEY_NAMES, KeyConfig, PlayState, glfw_key_name, press
from latent_controller.playground.script import KeyEvent, KeyScriptError, load_key_script, parse_key_script

__all__ = [
    "KEY_NAMES", "KeyConfig", "KeyEvent", "KeyScriptError", "PlayState", "glfw_key_name", "load_key_script",
    "parse_key_script", "press",
]
