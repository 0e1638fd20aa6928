"""Parameters tab: every parameter of the connected Crazyflie with its value, a search field, setting the
selected one (confirmed by the firmware) and storing it persistently."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, DataTable, Input, Static

from groundstation.app_services.params import ParamRow, filter_rows, param_rows, set_value, store_persistent


class ParametersPane(Vertical):
    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.rows: list[ParamRow] = []

    def compose(self) -> ComposeResult:
        yield Input(
            placeholder="search parameters (words of the name, e.g. pid rate roll)", id="param-search"
        )
        yield DataTable(id="param-table", cursor_type="row", zebra_stripes=True)
        with Horizontal(id="param-edit"):
            yield Static("select a parameter", id="param-selected", markup=False)
            yield Input(placeholder="new value", id="param-value")
            yield Button("Set", id="param-set", variant="primary")
            yield Button("Store persistently", id="param-store")
            yield Button("Reload", id="param-reload")

    def on_mount(self) -> None:
        self.query_one(DataTable).add_columns("parameter", "type", "access", "persistent", "value")

    def load(self, link) -> None:
        self.rows = param_rows(link.cf) if link is not None else []
        self._fill()

    def _fill(self) -> None:
        table = self.query_one(DataTable)
        table.clear()
        for row in filter_rows(self.rows, self.query_one("#param-search", Input).value):
            access = "RW" if row.writable else "RO"
            table.add_row(
                row.name, row.ctype, access, "yes" if row.persistent else "", row.value, key=row.name
            )

    def selected(self) -> ParamRow | None:
        table = self.query_one(DataTable)
        if not table.row_count:
            return None
        key = table.coordinate_to_cell_key(table.cursor_coordinate).row_key.value
        return next((r for r in self.rows if r.name == key), None)

    def on_input_changed(self, event: Input.Changed) -> None:
        if event.input.id == "param-search":
            self._fill()

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        row = self.selected()
        if row is not None:
            self.query_one("#param-selected", Static).update(f"{row.name} = {row.value}")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id == "param-value":
            self.set_selected()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        handlers = {
            "param-set": self.set_selected,
            "param-store": self.store_selected,
            "param-reload": self.reload,
        }
        if event.button.id in handlers:
            event.stop()
            handlers[event.button.id]()

    def reload(self) -> None:
        self.load(self.app.link)

    def set_selected(self) -> None:
        link, row = self.app.require_link("set parameter"), self.selected()
        if link is None or row is None:
            return
        text = self.query_one("#param-value", Input).value

        def work() -> None:
            value = set_value(link.cf, row, text)
            self.app.call_from_thread(self._after_set, row.name, value)

        self.app.run_task(f"set {row.name}", work)

    def _after_set(self, name: str, value: float) -> None:
        self.app.report(f"{name} = {value} (confirmed by the Crazyflie)")
        self.reload()

    def store_selected(self) -> None:
        link, row = self.app.require_link("store parameter"), self.selected()
        if link is None or row is None:
            return

        def work() -> None:
            store_persistent(link.cf, row.name)
            self.app.call_from_thread(self.app.report, f"{row.name} stored in the Crazyflie's EEPROM")

        self.app.run_task(f"store {row.name}", work)
