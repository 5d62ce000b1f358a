"""Draw the Orio demo mall (two floors) and write venues/orio/{ground,first}.png + venue.toml.

The team drew this venue; it is not a survey of any real building. Run: python tools/draw_orio.py
"""

from pathlib import Path

import cv2
import numpy as np

PX = 8                      # pixels per grid cell
OUT = Path(__file__).resolve().parent.parent / "venues" / "orio"

GROUND_NORTH = ["Bella Moda", "Sportissimo", "Libreria Orio", "Ottica Visione", "Tech Point",
                "Profumeria Rosa", "Calzature Milano", "Gioielleria Aurora", "Casa & Stile"]
GROUND_SOUTH = [("Supermercato Fresco", "supermarket", 2), ("Farmacia Orio", "pharmacy", 1),
                ("Restrooms (Ground)", "restroom", 1), ("Food Court", "food", 2),
                ("Caffè Centrale", "food", 1), ("Banca Lombarda", "bank", 1), ("Toys Planet", "shop", 1)]
FIRST_NORTH = ["Urban Jeans", "Kids Corner", "Home Deco", "Sound Store", "Beauty Lab", "Golf & Co", "Borse Chic"]
FIRST_SOUTH = [("Cinema Orio", "entertainment", 2), ("Pizzeria Napoli", "food", 1),
               ("Sushi Zen", "food", 1), ("Restrooms (First)", "restroom", 1), ("Gelateria Dolce", "food", 1)]


def rect(img, r0, c0, r1, c1, value=0):
    """Fill cells rows r0..r1-1, cols c0..c1-1."""
    img[r0 * PX:r1 * PX, c0 * PX:c1 * PX] = value


def label(img, text, r, c):
    cv2.putText(img, text, (c * PX, r * PX), cv2.FONT_HERSHEY_SIMPLEX, 0.33, 90, 1, cv2.LINE_AA)


def floor(rows, cols, north, south, entrances):
    img = np.full((rows * PX, cols * PX), 255, np.uint8)
    rect(img, 0, 0, 2, cols), rect(img, rows - 2, 0, rows, cols)
    rect(img, 0, 0, rows, 2), rect(img, 0, cols - 2, rows, cols)
    for r0, c0, r1, c1 in entrances:
        rect(img, r0, c0, r1, c1, 255)
    rect(img, 33, 2, 34, cols - 2)          # north shop fronts
    rect(img, 46, 2, 47, cols - 2)          # south shop fronts
    pois = []
    width = (cols - 4) // len(north)
    for i, name in enumerate(north):
        c0 = 2 + i * width
        c1 = cols - 2 if i == len(north) - 1 else c0 + width
        if i:
            rect(img, 2, c0, 33, c0 + 1)
        mid = (c0 + c1) // 2
        rect(img, 33, mid - 2, 34, mid + 2, 255)
        label(img, name, 20, c0 + 2)
        pois.append((name, "shop", 31, mid))
    units = sum(u for _, _, u in south)
    width = (cols - 4) // units
    c0 = 2
    for i, (name, cat, u) in enumerate(south):
        c1 = cols - 2 if i == len(south) - 1 else c0 + width * u
        if i:
            rect(img, 47, c0, rows - 2, c0 + 1)
        mid = (c0 + c1) // 2
        rect(img, 46, mid - 2, 47, mid + 2, 255)
        label(img, name, 62, c0 + 2)
        pois.append((name, cat, 48, mid))
        c0 = c1
    for pc in range(20, cols - 10, 24):      # planters and benches in the galleria
        rect(img, 39, pc, 41, pc + 3)
    return img, pois


def main():
    ground, gpois = floor(80, 130, GROUND_NORTH, GROUND_SOUTH, [(37, 0, 43, 2), (37, 128, 43, 130)])
    first, fpois = floor(80, 100, FIRST_NORTH, FIRST_SOUTH, [])
    for img in (ground, first):              # escalator and lift wells
        rect(img, 35, 56, 37, 62)
        rect(img, 43, 56, 45, 62)
    cv2.imwrite(str(OUT / "ground.png"), ground, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    cv2.imwrite(str(OUT / "first.png"), first, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    pois = [(f"g-{i:02d}", n, c, "L0", r, col) for i, (n, c, r, col) in enumerate(gpois)]
    pois += [(f"f-{i:02d}", n, c, "L1", r, col) for i, (n, c, r, col) in enumerate(fpois)]
    pois += [("info", "Information Desk", "information", "L0", 38, 70),
             ("entrance-west", "West Entrance", "entrance", "L0", 40, 3),
             ("entrance-east", "East Entrance", "entrance", "L0", 40, 126),
             ("parking", "Parking P1 (east exit)", "parking", "L0", 36, 125),
             ("atm", "ATM", "service", "L0", 44, 110),
             ("kiosk-first", "Kiosk First Floor", "information", "L1", 38, 40)]
    aliases = {"Restrooms (Ground)": ["toilets", "WC", "bagni"], "Restrooms (First)": ["toilets", "WC", "bagni"],
               "Food Court": ["restaurants", "ristoranti"], "Information Desk": ["help", "info point"],
               "Parking P1 (east exit)": ["car park", "parcheggio"], "Cinema Orio": ["movies", "cinema"]}
    lines = ['name = "orio"', 'title = "Orio Center"', "cell_size_m = 0.5",
             'public_url = "https://wayfinding.example.org/orio"', 'languages = ["en", "it"]', "",
             "[[floors]]", 'id = "L0"', 'name = "Ground Floor"', 'image = "ground.png"', "grid = [80, 130]",
             'rule = "majority"', "ordinal = 0", "",
             "[[floors]]", 'id = "L1"', 'name = "First Floor"', 'image = "first.png"', "grid = [80, 100]",
             'rule = "majority"', "ordinal = 1", ""]
    for pid, name, cat, fl, r, c in pois:
        lines += ["[[pois]]", f'id = "{pid}"', f'name = "{name}"', f'category = "{cat}"', f'floor = "{fl}"',
                  f"cell = [{r}, {c}]"]
        if name in aliases:
            lines.append("aliases = [" + ", ".join(f'"{a}"' for a in aliases[name]) + "]")
        if pid in ("info", "kiosk-first", "entrance-west"):
            lines.append("kiosk = true")
        lines.append("")
    lines += ["[[portals]]", 'id = "esc-up"', 'kind = "escalator"', 'name = "Escalator up"',
              'cells = [["L0", 38, 59], ["L1", 38, 59]]', "one_way = true", "cost_m = 12", "",
              "[[portals]]", 'id = "esc-down"', 'kind = "escalator"', 'name = "Escalator down"',
              'cells = [["L1", 42, 59], ["L0", 42, 59]]', "one_way = true", "cost_m = 12", "",
              "[[portals]]", 'id = "lift"', 'kind = "elevator"', 'name = "Lift"',
              'cells = [["L0", 36, 90], ["L1", 36, 90]]', "cost_m = 25", "",
              "[[portals]]", 'id = "stairs-west"', 'kind = "stairs"', 'name = "West stairs"',
              'cells = [["L0", 44, 12], ["L1", 44, 12]]', "cost_m = 10", ""]
    (OUT / "venue.toml").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
