"""Write the ``QMainWindow State`` of nav.rviz (run once with PyQt5, e.g. Debian's
python3-pyqt5: ``QT_QPA_PLATFORM=offscreen /usr/bin/python3 make_window_state.py``).

RViz 1 puts every panel in the left dock area unless the config carries Qt's saved window
state; this builds a window with RViz's object names (the dock widgets are named after their
panels, the tool bar "Tools") in the layout nav.rviz wants (Displays, Tool Properties and
Views on the left, 280 px wide, Time at the bottom; the render panel gets the rest) and prints
``saveState()`` in the hex form RViz 1.14 writes (lower case, no ``0x``).
"""

from __future__ import annotations

from PyQt5.QtCore import Qt  # type: ignore[import-not-found]
from PyQt5.QtWidgets import (  # type: ignore[import-not-found]
    QApplication,
    QDockWidget,
    QMainWindow,
    QWidget,
)

WIDTH, HEIGHT = 1280, 800
LEFT = ("Displays", "Tool Properties", "Views")
RIGHT: tuple[str, ...] = ()
BOTTOM = ("Time",)


def main() -> None:
    app = QApplication([])
    win = QMainWindow()
    win.setCentralWidget(QWidget())
    bar = win.addToolBar("Tools")
    bar.setObjectName("Tools")
    docks: dict[str, QDockWidget] = {}
    for names, area in ((LEFT, Qt.LeftDockWidgetArea), (RIGHT, Qt.RightDockWidgetArea)):
        for name in names:
            d = QDockWidget(name)
            d.setObjectName(name)
            d.setWidget(QWidget())
            win.addDockWidget(area, d)
            docks[name] = d
    for name in BOTTOM:
        d = QDockWidget(name)
        d.setObjectName(name)
        d.setWidget(QWidget())
        win.addDockWidget(Qt.BottomDockWidgetArea, d)
        docks[name] = d
    win.resize(WIDTH, HEIGHT)
    win.show()
    app.processEvents()
    win.resizeDocks([docks["Displays"]], [280], Qt.Horizontal)
    win.resizeDocks(
        [docks["Displays"], docks["Tool Properties"], docks["Views"]], [330, 110, 160], Qt.Vertical
    )
    win.resizeDocks([docks["Time"]], [60], Qt.Vertical)
    app.processEvents()
    print(bytes(win.saveState().toHex()).decode())


if __name__ == "__main__":
    main()
