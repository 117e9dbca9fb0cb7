//! Semantic categories: id, name, colour (so RGB carries semantics) and typical size.

/// Semantic ids written into the `semantic` image. 0 is "nothing" (never rendered in a closed
/// scene).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Category {
    Void = 0,
    Floor = 1,
    Wall = 2,
    Ceiling = 3,
    Door = 4,
    Person = 5,
    Bed = 6,
    Chair = 7,
    Table = 8,
    Sofa = 9,
    Cabinet = 10,
    Plant = 11,
    Toilet = 12,
    Tv = 13,
    Sink = 14,
    Shelf = 15,
    Counter = 16,
    Refrigerator = 17,
    Bathtub = 18,
    Pillar = 19,
    Clutter = 20,
}

pub const ALL: [Category; 21] = [
    Category::Void,
    Category::Floor,
    Category::Wall,
    Category::Ceiling,
    Category::Door,
    Category::Person,
    Category::Bed,
    Category::Chair,
    Category::Table,
    Category::Sofa,
    Category::Cabinet,
    Category::Plant,
    Category::Toilet,
    Category::Tv,
    Category::Sink,
    Category::Shelf,
    Category::Counter,
    Category::Refrigerator,
    Category::Bathtub,
    Category::Pillar,
    Category::Clutter,
];

/// Footprint range (long side, short side) and height of a furniture category.
pub struct Size {
    pub long: (f32, f32),
    pub short: (f32, f32),
    pub height: (f32, f32),
}

impl Category {
    pub fn id(self) -> u8 {
        self as u8
    }

    pub fn name(self) -> &'static str {
        match self {
            Category::Void => "void",
            Category::Floor => "floor",
            Category::Wall => "wall",
            Category::Ceiling => "ceiling",
            Category::Door => "door",
            Category::Person => "person",
            Category::Bed => "bed",
            Category::Chair => "chair",
            Category::Table => "table",
            Category::Sofa => "sofa",
            Category::Cabinet => "cabinet",
            Category::Plant => "plant",
            Category::Toilet => "toilet",
            Category::Tv => "tv",
            Category::Sink => "sink",
            Category::Shelf => "shelf",
            Category::Counter => "counter",
            Category::Refrigerator => "refrigerator",
            Category::Bathtub => "bathtub",
            Category::Pillar => "pillar",
            Category::Clutter => "clutter",
        }
    }

    pub fn from_name(name: &str) -> Option<Category> {
        ALL.iter().copied().find(|c| c.name() == name)
    }

    /// Categories a scene file may use for furniture.
    pub fn furniture() -> impl Iterator<Item = Category> {
        ALL.iter().copied().filter(|c| c.id() >= Category::Bed.id())
    }

    pub fn color(self) -> [u8; 3] {
        match self {
            Category::Void => [0, 0, 0],
            Category::Floor => [150, 120, 90],
            Category::Wall => [200, 200, 195],
            Category::Ceiling => [236, 236, 230],
            Category::Door => [120, 78, 40],
            Category::Person => [200, 60, 140],
            Category::Bed => [190, 55, 55],
            Category::Chair => [225, 150, 30],
            Category::Table => [130, 85, 45],
            Category::Sofa => [50, 85, 175],
            Category::Cabinet => [140, 100, 175],
            Category::Plant => [40, 150, 55],
            Category::Toilet => [245, 245, 250],
            Category::Tv => [22, 22, 28],
            Category::Sink => [160, 205, 220],
            Category::Shelf => [95, 60, 40],
            Category::Counter => [85, 90, 105],
            Category::Refrigerator => [215, 220, 225],
            Category::Bathtub => [200, 225, 240],
            Category::Pillar => [175, 170, 160],
            Category::Clutter => [200, 175, 90],
        }
    }

    pub fn size(self) -> Size {
        let s = |long, short, height| Size {
            long,
            short,
            height,
        };
        match self {
            Category::Bed => s((1.9, 2.1), (1.0, 1.7), (0.45, 0.6)),
            Category::Chair => s((0.42, 0.5), (0.42, 0.5), (0.8, 0.95)),
            Category::Table => s((0.9, 1.7), (0.7, 1.0), (0.72, 0.78)),
            Category::Sofa => s((1.6, 2.4), (0.8, 0.95), (0.8, 0.9)),
            Category::Cabinet => s((0.6, 1.2), (0.4, 0.6), (0.8, 1.9)),
            Category::Plant => s((0.3, 0.5), (0.3, 0.5), (0.6, 1.4)),
            Category::Toilet => s((0.6, 0.7), (0.38, 0.45), (0.7, 0.8)),
            Category::Tv => s((1.0, 1.6), (0.35, 0.45), (1.0, 1.25)),
            Category::Sink => s((0.5, 0.8), (0.4, 0.5), (0.85, 0.9)),
            Category::Shelf => s((0.8, 1.2), (0.3, 0.4), (1.6, 2.0)),
            Category::Counter => s((1.6, 3.0), (0.6, 0.65), (0.88, 0.92)),
            Category::Refrigerator => s((0.65, 0.75), (0.65, 0.75), (1.7, 1.9)),
            Category::Bathtub => s((1.5, 1.7), (0.7, 0.8), (0.5, 0.6)),
            Category::Pillar => s((0.3, 0.45), (0.3, 0.45), (2.5, 2.5)),
            Category::Clutter => s((0.3, 0.6), (0.25, 0.5), (0.2, 0.6)),
            _ => s((0.5, 0.5), (0.5, 0.5), (0.5, 0.5)),
        }
    }
}

/// Names of the furniture categories, for error messages.
pub fn known_names() -> String {
    Category::furniture()
        .map(Category::name)
        .collect::<Vec<_>>()
        .join(", ")
}
