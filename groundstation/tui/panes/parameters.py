"""Parameters tab: every parameter of the connected Crazyflie with its value, a search field, setting the
selected one (confirmed by the firmware) and storing it persistently."""

from __future__ import annotations

from textual import on, work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.message import Message
from textual.widgets import Button, DataTable, Input, Static

from groundstation.app_services.params import ParamRow, filter_rows, param_rows, set_value, store_persistent
from groundstation.tui.pane import Pane


class ParametersPane(Pane):
    class ValueSet(Message, bubble=False):
        """The Crazyflie confirmed ``name = value``."""

        def __init__(self, name: str, value: float) -> None:
            super().__init__()
            self.name = name
            self.value = value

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
        self.rows = param_rows(link) if link is not None else []
        self._fill()

    @on(Input.Changed, "#param-search")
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

    @on(DataTable.RowHighlighted, "#param-table")
    def _show_selected(self) -> None:
        row = self.selected()
        if row is not None:
            self.query_one("#param-selected", Static).update(f"{row.name} = {row.value}")

    @on(Button.Pressed, "#param-reload")
    def reload(self) -> None:
        self.load(self.app.link)

    @on(Button.Pressed, "#param-set")
    @on(Input.Submitted, "#param-value")
    def set_selected(self) -> None:
        link, row = self.app.require_link("set parameter"), self.selected()
        if link is None or row is None:
            return
        self._set(link, row, self.query_one("#param-value", Input).value)

    @work(thread=True, name="set parameter", group="parameters", exit_on_error=False)
    def _set(self, link, row: ParamRow, text: str) -> None:
        self.post_message(self.ValueSet(row.name, set_value(link, row, text)))

    @on(ValueSet)
    def _after_set(self, message: ValueSet) -> None:
        self.report(f"{message.name} = {message.value} (confirmed by the Crazyflie)")
        self.reload()

    @on(Button.Pressed, "#param-store")
    def store_selected(self) -> None:
        link, row = self.app.require_link("store parameter"), self.selected()
        if link is None or row is None:
            return
        self._store(link, row.name)

    @work(thread=True, name="store parameter", group="parameters", exit_on_error=False)
    def _store(self, link, name: str) -> None:
        store_persistent(link, name)
        self.report(f"{name} stored in the Crazyflie's EEPROM")
