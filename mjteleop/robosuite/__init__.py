"""The one place for robosuite compatibility: element names, the MuJoCo-3.x model_file, env_info.

robosuite's tools look up elements by name, run on MuJoCo 3.x and rebuild their environment from
``env_info``. :mod:`.names` adds the names the bundled Panda scenes lack (placeholders only, no
physics), :mod:`.model_file` writes MJCF that MuJoCo 3.3 .. 3.9 compiles, and :mod:`.env_info`
says which robosuite environment and controller a recorded file corresponds to.
"""
