"""The cells of a line of a CSV export, and whether a cell is a number (Vicon, Delsys)."""

__all__ = ["cells", "is_number"]


def cells(line: str) -> list[str]:
    """The comma-separated cells of one line, stripped of spaces and double quotes."""
    return [cell.strip().strip('"').strip() for cell in line.rstrip("\r\n").split(",")]


def is_number(text: str) -> bool:
    """Whether ``float`` reads the cell."""
    try:
        float(text)
    except ValueError:
        return False
    return True
