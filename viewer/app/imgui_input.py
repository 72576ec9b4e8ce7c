"""Forward moderngl-window input to ImGui (io.add_*_event), and say whether ImGui took it."""

from __future__ import annotations

from imgui_bundle import imgui

# moderngl-window mouse buttons (1 left, 2 right, 3 middle) -> ImGui (0 left, 1 right, 2 middle)
MOUSE_BUTTONS = {1: 0, 2: 1, 3: 2}


def key_map(keys) -> dict:
    """moderngl-window key constants (backend-specific values) -> imgui.Key."""
    m = {}
    named = {
        "TAB": imgui.Key.tab, "LEFT": imgui.Key.left_arrow, "RIGHT": imgui.Key.right_arrow, "UP": imgui.Key.up_arrow,
        "DOWN": imgui.Key.down_arrow, "PAGE_UP": imgui.Key.page_up, "PAGE_DOWN": imgui.Key.page_down,
        "HOME": imgui.Key.home, "END": imgui.Key.end, "INSERT": imgui.Key.insert, "DELETE": imgui.Key.delete,
        "BACKSPACE": imgui.Key.backspace, "SPACE": imgui.Key.space, "ENTER": imgui.Key.enter,
        "ESCAPE": imgui.Key.escape, "MINUS": imgui.Key.minus, "PERIOD": imgui.Key.period, "COMMA": imgui.Key.comma,
        "SLASH": imgui.Key.slash,
    }
    for name, k in named.items():
        v = getattr(keys, name, "undefined")
        if v != "undefined":
            m[v] = k
    for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZ":
        v = getattr(keys, c, "undefined")
        if v != "undefined":
            m[v] = getattr(imgui.Key, c.lower())
    for d in range(10):
        v = getattr(keys, f"NUMBER_{d}", "undefined")
        if v != "undefined":
            m[v] = getattr(imgui.Key, f"_{d}")
    return m


class ImGuiInput:
    def __init__(self, keys):
        self.io = imgui.get_io()
        self.keys = keys
        self.map = key_map(keys)

    def mouse_position(self, x: float, y: float) -> None:
        self.io.add_mouse_pos_event(float(x), float(y))

    def mouse_button(self, button: int, down: bool) -> None:
        if button in MOUSE_BUTTONS:
            self.io.add_mouse_button_event(MOUSE_BUTTONS[button], down)

    def scroll(self, dx: float, dy: float) -> None:
        self.io.add_mouse_wheel_event(float(dx), float(dy))

    def key(self, key, down: bool, modifiers) -> None:
        io = self.io
        io.add_key_event(imgui.Key.mod_ctrl, bool(modifiers.ctrl))
        io.add_key_event(imgui.Key.mod_shift, bool(modifiers.shift))
        io.add_key_event(imgui.Key.mod_alt, bool(modifiers.alt))
        if key in self.map:
            io.add_key_event(self.map[key], down)

    def char(self, text: str) -> None:
        for ch in text:
            self.io.add_input_character(ord(ch))

    @property
    def wants_mouse(self) -> bool:
        return bool(self.io.want_capture_mouse)

    @property
    def wants_keyboard(self) -> bool:
        return bool(self.io.want_capture_keyboard)
