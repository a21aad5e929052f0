//! What an element is, by namespace URI and local name: CityGML 1.0, 2.0
//! and 3.0 modules, GML 3.1 / 3.2, xAL, xlink, and everything else (ADEs).
//! Prefixes never matter.

use crate::model::SurfaceType;

/// The family of a namespace URI.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Ns {
    /// A CityGML module (any version), with the version's major number.
    CityGml(u8),
    /// GML 3.1 (`http://www.opengis.net/gml`) or 3.2.
    Gml,
    /// Address schemas (xAL 2 and 3, OASIS CIQ) and other harmless helpers
    /// (xlink, xsi, SMIL).
    Helper,
    /// No namespace.
    None,
    /// Anything else: an Application Domain Extension or a foreign schema.
    Other,
}

/// Classifies a namespace URI.
pub(crate) fn classify_ns(uri: &str) -> Ns {
    if let Some(rest) = uri
        .strip_prefix("http://www.opengis.net/citygml")
        .or_else(|| uri.strip_prefix("http://www.citygml.org/citygml"))
    {
        let version = if rest.ends_with("/3.0") {
            3
        } else if rest.ends_with("/1.0") {
            1
        } else {
            2
        };
        return Ns::CityGml(version);
    }
    if uri == "http://www.opengis.net/gml" || uri.starts_with("http://www.opengis.net/gml/") {
        return Ns::Gml;
    }
    if uri.starts_with("urn:oasis:names:tc:ciq")
        || uri == "http://www.w3.org/1999/xlink"
        || uri == "http://www.w3.org/2001/XMLSchema-instance"
        || uri.starts_with("http://www.w3.org/2001/SMIL20")
    {
        return Ns::Helper;
    }
    Ns::Other
}

/// How a city object's own geometry (outside thematic surfaces) is typed.
pub(crate) fn object_default_surface(kind: &str) -> SurfaceType {
    match kind {
        "PlantCover" | "SolitaryVegetationObject" => SurfaceType::Vegetation,
        "ReliefFeature" | "TINRelief" => SurfaceType::Terrain,
        "WaterBody" => SurfaceType::Water,
        "Road"
        | "Railway"
        | "Track"
        | "Square"
        | "TransportationComplex"
        | "Waterway"
        | "Intersection"
        | "Section" => SurfaceType::Traffic,
        _ => SurfaceType::Unclassified,
    }
}

/// The CityGML city objects the reader emits, by local name.
pub(crate) fn object_kind(local: &str) -> Option<&'static str> {
    Some(match local {
        "Building" => "Building",
        "BuildingPart" => "BuildingPart",
        "BuildingInstallation" => "BuildingInstallation",
        "BuildingConstructiveElement" => "BuildingConstructiveElement",
        "Bridge" => "Bridge",
        "BridgePart" => "BridgePart",
        "BridgeInstallation" => "BridgeInstallation",
        "BridgeConstructionElement" => "BridgeConstructionElement",
        "BridgeConstructiveElement" => "BridgeConstructiveElement",
        "Tunnel" => "Tunnel",
        "TunnelPart" => "TunnelPart",
        "TunnelInstallation" => "TunnelInstallation",
        "TunnelConstructiveElement" => "TunnelConstructiveElement",
        "ReliefFeature" => "ReliefFeature",
        "TINRelief" => "TINRelief",
        "Road" => "Road",
        "Railway" => "Railway",
        "Track" => "Track",
        "Square" => "Square",
        "TransportationComplex" => "TransportationComplex",
        "Waterway" => "Waterway",
        "Intersection" => "Intersection",
        "Section" => "Section",
        "WaterBody" => "WaterBody",
        "PlantCover" => "PlantCover",
        "SolitaryVegetationObject" => "SolitaryVegetationObject",
        "CityFurniture" => "CityFurniture",
        "LandUse" => "LandUse",
        "GenericCityObject" => "GenericCityObject",
        "GenericOccupiedSpace" => "GenericOccupiedSpace",
        "GenericUnoccupiedSpace" => "GenericUnoccupiedSpace",
        "GenericLogicalSpace" => "GenericLogicalSpace",
        "OtherConstruction" => "OtherConstruction",
        _ => return None,
    })
}

/// Relief components that are read over, each counted.
pub(crate) fn is_skipped_relief(local: &str) -> bool {
    matches!(
        local,
        "MassPointRelief" | "BreaklineRelief" | "RasterRelief"
    )
}

/// Spaces inside an object whose surfaces are all interior: LoD4 rooms and
/// interior installations, CityGML 3.0 storeys, rooms, units, furniture.
pub(crate) fn is_interior_space(local: &str) -> bool {
    matches!(
        local,
        "Room"
            | "IntBuildingInstallation"
            | "BuildingFurniture"
            | "BuildingRoom"
            | "Storey"
            | "BuildingUnit"
            | "HollowSpace"
            | "IntTunnelInstallation"
            | "TunnelFurniture"
            | "BridgeRoom"
            | "IntBridgeInstallation"
            | "BridgeFurniture"
    )
}

/// Thematic (boundary) surfaces and what they are for light.
pub(crate) fn thematic_surface(local: &str) -> Option<SurfaceType> {
    Some(match local {
        "RoofSurface" => SurfaceType::Roof,
        "WallSurface" => SurfaceType::Wall,
        "GroundSurface" | "WaterGroundSurface" => SurfaceType::Ground,
        "ClosureSurface" | "WaterClosureSurface" => SurfaceType::Closure,
        "OuterCeilingSurface" => SurfaceType::OuterCeiling,
        "OuterFloorSurface" => SurfaceType::OuterFloor,
        "Door" | "DoorSurface" => SurfaceType::Door,
        "Window" | "WindowSurface" => SurfaceType::Window,
        "InteriorWallSurface" | "FloorSurface" | "CeilingSurface" => SurfaceType::Interior,
        "TrafficArea" | "AuxiliaryTrafficArea" | "Marking" => SurfaceType::Traffic,
        "WaterSurface" => SurfaceType::Water,
        "GenericThematicSurface" => SurfaceType::Unclassified,
        _ => return None,
    })
}

/// What a `lodN…` property holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LodProperty {
    /// Surfaces or solids of LoD n.
    Geometry(u8),
    /// An ImplicitGeometry of LoD n.
    Implicit(u8),
    /// Curves, points, terrain intersections: nothing that has area.
    Ignored,
}

/// Parses a property name such as `lod2Solid`, `lod3MultiSurface`,
/// `lod1ImplicitRepresentation`, `lod2TerrainIntersection`.
pub(crate) fn lod_property(local: &str) -> Option<LodProperty> {
    let rest = local.strip_prefix("lod")?;
    let digit = *rest.as_bytes().first()?;
    if !(b'0'..=b'4').contains(&digit) {
        return None;
    }
    let what = &rest[1..];
    if what.is_empty() {
        return None;
    }
    Some(if what.contains("Implicit") {
        LodProperty::Implicit(digit - b'0')
    } else if what.contains("TerrainIntersection")
        || what.contains("Curve")
        || what.contains("Point")
        || what.contains("Network")
    {
        LodProperty::Ignored
    } else {
        LodProperty::Geometry(digit - b'0')
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_classify_by_uri_not_prefix() {
        assert_eq!(
            classify_ns("http://www.opengis.net/citygml/building/2.0"),
            Ns::CityGml(2)
        );
        assert_eq!(
            classify_ns("http://www.opengis.net/citygml/1.0"),
            Ns::CityGml(1)
        );
        assert_eq!(
            classify_ns("http://www.opengis.net/citygml/3.0"),
            Ns::CityGml(3)
        );
        assert_eq!(classify_ns("http://www.opengis.net/gml/3.2"), Ns::Gml);
        assert_eq!(classify_ns("http://www.opengis.net/gml"), Ns::Gml);
        assert_eq!(
            classify_ns("https://www.geospatial.jp/iur/uro/2.0"),
            Ns::Other
        );
        assert_eq!(classify_ns("urn:oasis:names:tc:ciq:xal:3"), Ns::Helper);
    }

    #[test]
    fn lod_properties_parse() {
        assert_eq!(lod_property("lod2Solid"), Some(LodProperty::Geometry(2)));
        assert_eq!(
            lod_property("lod2MultiSurface"),
            Some(LodProperty::Geometry(2))
        );
        assert_eq!(
            lod_property("lod1ImplicitRepresentation"),
            Some(LodProperty::Implicit(1))
        );
        assert_eq!(
            lod_property("lod2TerrainIntersection"),
            Some(LodProperty::Ignored)
        );
        assert_eq!(lod_property("lod2MultiCurve"), Some(LodProperty::Ignored));
        assert_eq!(lod_property("lod"), None);
        assert_eq!(lod_property("lodging"), None);
    }
}
