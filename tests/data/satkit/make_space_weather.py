"""Write sw_const_f150_ap15.csv: a CelesTrak-format (SW-All.csv) space-weather table with constant
F10.7 = F10.7A = 150 sfu (observed, adjusted, 81-day means) and all eight 3-hourly ap = Ap = 15
(Kp 3o) for every day of 2024, so that satkit's NRLMSISE-00 sees the validation case's constant
space weather. Run: python tests/data/satkit/make_space_weather.py
"""
import datetime as dt
from pathlib import Path

HEADER = ("DATE,BSRN,ND,KP1,KP2,KP3,KP4,KP5,KP6,KP7,KP8,KP_SUM,AP1,AP2,AP3,AP4,AP5,AP6,AP7,AP8,"
          "AP_AVG,CP,C9,ISN,F10.7_OBS,F10.7_ADJ,F10.7_DATA_TYPE,F10.7_OBS_CENTER81,"
          "F10.7_OBS_LAST81,F10.7_ADJ_CENTER81,F10.7_ADJ_LAST81")


def main() -> None:
    rows = [HEADER]
    day = dt.date(2024, 1, 1)
    while day <= dt.date(2024, 12, 31):
        rows.append(f"{day.isoformat()},2600,1," + ",".join(["30"] * 8) + ",240,"
                    + ",".join(["15"] * 8) + ",15,0.8,4,100,150.0,150.0,OBS,150.0,150.0,150.0,150.0")
        day += dt.timedelta(days=1)
    Path(__file__).with_name("sw_const_f150_ap15.csv").write_text("\n".join(rows) + "\n")


if __name__ == "__main__":
    main()
