import json

import geopandas as gpd
import numpy as np
import pytest
import shapely

from uamlit.data.buildings import FT_M, BuildingDataError, load_buildings, resolve_buildings_path

SQUARE = [(-73.99, 40.75), (-73.98, 40.75), (-73.98, 40.76), (-73.99, 40.76), (-73.99, 40.75)]
BOWTIE = [(-73.97, 40.75), (-73.96, 40.76), (-73.96, 40.75), (-73.97, 40.76), (-73.97, 40.75)]


def _fc(features, crs=None):
    fc = {"type": "FeatureCollection", "features": features}
    if crs:
        fc["crs"] = {"type": "name", "properties": {"name": crs}}
    return fc


def _feat(props, ring=SQUARE):
    return {"type": "Feature", "properties": props, "geometry": {"type": "Polygon", "coordinates": [ring]}}


def _write(tmp_path, name, obj):
    p = tmp_path / name
    p.write_text(json.dumps(obj) if not isinstance(obj, str) else obj)
    return p


@pytest.mark.parametrize("roof,ground", [("height_roof", "ground_elevation"), ("heightroof", "groundelev")])
def test_open_data_geojson_both_schemas(tmp_path, roof, ground):
    feats = [
        _feat({"bin": "1", roof: 300, ground: 40}),
        _feat({"bin": "2", roof: 0, ground: 40}),        # unknown height
        _feat({"bin": "3", roof: 250, ground: None}),    # unknown ground
        _feat({"bin": "4", roof: 200, ground: 30}, BOWTIE),  # invalid geometry
    ]
    d = load_buildings(_write(tmp_path, "fp.geojson", _fc(feats)))
    b = d.buildings
    assert list(b["id"]) == ["1", "2", "3", "4"]
    assert b["top_amsl_m"].iloc[0] == pytest.approx(340 * FT_M)
    assert np.isnan(b["top_amsl_m"].iloc[1]) and not b["height_known"].iloc[1]
    assert b["top_amsl_m"].iloc[2] == pytest.approx(250 * FT_M)
    assert (d.n_unknown_height, d.n_unknown_ground, d.n_repaired) == (1, 1, 1)
    assert b.geometry.is_valid.all() and b.crs.to_epsg() == 4326
    assert "1 with unknown height" in d.report() and "1 invalid geometries repaired" in d.report()
    assert set(b["source"]) == {"nyc_open_data_footprints"}


def test_open_data_csv_with_wkt(tmp_path):
    wkt = shapely.Polygon(SQUARE).wkt
    p = _write(tmp_path, "fp.csv", f'bin,height_roof,ground_elevation,the_geom\n7,400,20,"{wkt}"\n8,,20,"{wkt}"\n')
    d = load_buildings(p)
    assert d.n_features == 2 and d.n_unknown_height == 1
    assert d.buildings["top_amsl_m"].iloc[0] == pytest.approx(420 * FT_M)


def test_geopackage_and_geoparquet_with_top_amsl(tmp_path):
    gdf = gpd.GeoDataFrame({"id": ["a", "b"], "top_amsl_m": [120.0, 90.0]},
                           geometry=[shapely.Polygon(SQUARE)] * 2, crs="EPSG:4326")
    gdf.to_file(tmp_path / "b.gpkg")
    gdf.to_crs("EPSG:32118").to_parquet(tmp_path / "b.parquet")  # a projected CRS is reprojected
    for name in ("b.gpkg", "b.parquet"):
        d = load_buildings(tmp_path / name)
        assert list(d.buildings["top_amsl_m"]) == [120.0, 90.0]
        assert d.schema == "top_amsl_m"
        assert d.buildings.total_bounds == pytest.approx([-73.99, 40.75, -73.98, 40.76], abs=1e-7)


def test_error_missing_file(tmp_path, monkeypatch):
    import uamlit.data.buildings as b

    monkeypatch.delenv("UAMLIT_BUILDINGS", raising=False)
    monkeypatch.setattr(b, "EMBEDDED_BUILDINGS", tmp_path / "gone.parquet")
    with pytest.raises(BuildingDataError, match="no building file given and the embedded default .* is missing"):
        resolve_buildings_path(None)
    with pytest.raises(BuildingDataError, match="does not exist"):
        load_buildings(tmp_path / "nope.geojson")
    with pytest.raises(BuildingDataError, match="is a directory, not a file"):
        load_buildings(tmp_path)


def test_embedded_default_loads_without_env_or_shared(monkeypatch, capsys):
    """No --buildings, no $UAMLIT_BUILDINGS, no ../shared: the embedded GeoParquet, fast."""
    import time

    from uamlit.data.buildings import EMBEDDED_BUILDINGS, buildings_choice

    monkeypatch.delenv("UAMLIT_BUILDINGS", raising=False)
    monkeypatch.setenv("HOME", "/nonexistent")
    assert resolve_buildings_path(None) == EMBEDDED_BUILDINGS and buildings_choice(None) == "embedded default"
    assert "shared" not in EMBEDDED_BUILDINGS.parts
    t0 = time.perf_counter()
    d = load_buildings(None)
    dt = time.perf_counter() - t0
    with capsys.disabled():
        print(f"\n[embedded buildings: {d.n_features} features loaded in {dt:.3f} s]")
    assert d.n_features == 7867 and d.schema == "shared_tall" and d.path == EMBEDDED_BUILDINGS
    assert "FAA Digital Obstacle File 2024-02-18" in d.vintage and "2014" in d.vintage
    b = d.buildings
    assert b["id"].is_unique and b["top_amsl_m"].max() == pytest.approx(550.5, abs=0.1)   # One WTC
    assert set(b["source"]) == {"nyc_doitt_3d_2014", "osm_2025-01-25_midtown", "osm_2024-05-29_lower",
                                "faa_dof_2024-02-18"}


def test_gzipped_geojson_is_read(tmp_path):
    import gzip

    p = tmp_path / "fp.geojson.gz"
    p.write_bytes(gzip.compress(json.dumps(_fc([_feat({"top_amsl_m": 100})])).encode()))
    assert load_buildings(p).n_features == 1


def test_env_variable_names_the_file(tmp_path, monkeypatch):
    p = _write(tmp_path, "fp.geojson", _fc([_feat({"top_amsl_m": 100})]))
    monkeypatch.setenv("UAMLIT_BUILDINGS", str(p))
    assert load_buildings().path == p


@pytest.mark.parametrize("content,match", [
    (_fc([]), "no features"),
    (_fc([_feat({"name": "x"})]), "no height column"),
    (_fc([_feat({"height_roof": 100})]), "no 'ground_elevation'"),
    ("{not json", "cannot read"),
    (_fc([_feat({"top_amsl_m": 100}, [(y, x) for x, y in SQUARE])]), "swapped"),
    (_fc([_feat({"top_amsl_m": 100}, [(x * 1e4, y * 1e4) for x, y in SQUARE])]), "wrong CRS"),
    (_fc([_feat({"top_amsl_m": 100}, [(x + 100, y) for x, y in SQUARE])]), "not in New York City"),
])
def test_bad_input_names_file_and_problem(tmp_path, content, match):
    p = _write(tmp_path, "bad.geojson", content)
    with pytest.raises(BuildingDataError, match=match) as info:
        load_buildings(p)
    assert "bad.geojson" in str(info.value)


def test_csv_without_geometry_column(tmp_path):
    p = _write(tmp_path, "x.csv", "bin,height_roof,ground_elevation\n1,2,3\n")
    with pytest.raises(BuildingDataError, match="no WKT geometry column"):
        load_buildings(p)


@pytest.mark.realdata
def test_shared_file(buildings_path):
    d = load_buildings(buildings_path)
    b = d.buildings
    assert d.schema == "shared_tall" and d.n_features == 7867
    assert b["id"].is_unique and d.n_unknown_height == 0
    esb = b[b["id"] == "osm:34633854"].iloc[0]
    assert esb["top_amsl_m"] == pytest.approx(458.7, abs=0.1)
    assert set(b["source"]) == {"nyc_doitt_3d_2014", "osm_2025-01-25_midtown", "osm_2024-05-29_lower",
                                "faa_dof_2024-02-18"}
