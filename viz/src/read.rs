//! Reading a recording back with rerun's dataframe reader: the checks the tests of this crate
//! and of the workbench make on `.rrd` files. These helpers panic on a malformed file (they
//! serve tests and inspection scripts).

use rerun::Loggable;
use rerun::dataframe::external::arrow::array::{Array, AsArray};
use rerun::dataframe::external::re_chunk_store::ViewContentsSelector;
use rerun::dataframe::external::re_chunk_store::{ColumnDescriptor, ComponentColumnDescriptor};
use rerun::dataframe::{
    ChunkStoreConfig, EntityPath, EntityPathFilter, QueryEngine, QueryExpression, StorageEngine, StoreKind,
};
use std::collections::BTreeMap;
use std::path::Path;

pub type Engine = QueryEngine<StorageEngine>;

/// The recording and the blueprint of an `.rrd` file.
pub fn open(path: &Path) -> (Engine, Option<Engine>) {
    let engines = QueryEngine::from_rrd_filepath(&ChunkStoreConfig::DEFAULT, path).expect("rrd file reads back");
    let (mut recordings, mut blueprints) = (Vec::new(), Vec::new());
    for (id, engine) in engines {
        match id.kind() {
            StoreKind::Recording => recordings.push(engine),
            StoreKind::Blueprint => blueprints.push(engine),
        }
    }
    assert_eq!(recordings.len(), 1, "one recording in the file");
    assert!(blueprints.len() <= 1, "at most one blueprint in the file");
    (recordings.pop().unwrap(), blueprints.pop())
}

/// A container or view of a blueprint's layout, as the viewer would read it (the latest value of
/// each component, walking from the viewport's root container).
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Container {
        /// `Tabs`, `Horizontal`, `Vertical` or `Grid`.
        kind: String,
        name: String,
        children: Vec<Item>,
        /// The active tab, an index into `children`.
        active: Option<usize>,
        /// Column or row shares, if set.
        shares: Vec<f32>,
    },
    View(ViewInfo),
}

#[derive(Debug, Clone, PartialEq)]
pub struct ViewInfo {
    /// Blueprint entity, `/view/<uuid>` (its properties are below it).
    pub path: String,
    /// `3D`, `TimeSeries`, `BarChart`, ...
    pub class: String,
    pub name: String,
    pub origin: String,
    /// The view's entity query expressions.
    pub contents: Vec<String>,
}

impl Item {
    /// Every view below (and including) this item, depth first.
    pub fn views(&self) -> Vec<&ViewInfo> {
        match self {
            Item::View(v) => vec![v],
            Item::Container { children, .. } => children.iter().flat_map(Item::views).collect(),
        }
    }

    /// The child container or view named `name`.
    pub fn child(&self, name: &str) -> Option<&Item> {
        match self {
            Item::Container { children, .. } => children.iter().find(|c| c.name() == name),
            Item::View(_) => None,
        }
    }

    pub fn name(&self) -> &str {
        match self {
            Item::Container { name, .. } => name,
            Item::View(v) => &v.name,
        }
    }
}

/// The last value of a blueprint component, if it is stored.
pub fn latest<C: Loggable>(blueprint: &Engine, entity: &str, component: &str) -> Option<Vec<C>> {
    column(blueprint, entity, component)?;
    rows(blueprint, entity, component, Some("blueprint")).pop()
}

fn rooted(path: &str) -> String {
    if path.starts_with('/') { path.to_owned() } else { format!("/{path}") }
}

fn item(blueprint: &Engine, path: &str) -> Item {
    use rerun::blueprint::components as bc;
    let name = |archetype: &str| {
        latest::<rerun::components::Name>(blueprint, path, &format!("{archetype}:display_name"))
            .and_then(|n| n.first().map(|n| n.0.as_str().to_owned()))
            .unwrap_or_default()
    };
    if path.starts_with("/view/") {
        let class: Vec<bc::ViewClass> =
            latest(blueprint, path, "ViewBlueprint:class_identifier").expect("a view has a class");
        let origin: Vec<bc::ViewOrigin> =
            latest(blueprint, path, "ViewBlueprint:space_origin").expect("a view has an origin");
        let contents: Vec<bc::QueryExpression> =
            latest(blueprint, &format!("{path}/ViewContents"), "ViewContents:query").unwrap_or_default();
        return Item::View(ViewInfo {
            path: path.to_owned(),
            class: class[0].0.as_str().to_owned(),
            name: name("ViewBlueprint"),
            origin: origin[0].0.to_string(),
            contents: contents.iter().map(|q| q.0.as_str().to_owned()).collect(),
        });
    }
    let kind: Vec<bc::ContainerKind> =
        latest(blueprint, path, "ContainerBlueprint:container_kind").expect("a container has a kind");
    let contents: Vec<bc::IncludedContent> = latest(blueprint, path, "ContainerBlueprint:contents").unwrap_or_default();
    let child_paths: Vec<String> = contents.iter().map(|c| rooted(c.0.as_str())).collect();
    let active = latest::<bc::ActiveTab>(blueprint, path, "ContainerBlueprint:active_tab")
        .and_then(|t| t.first().map(|t| rooted(t.0.as_str())))
        .and_then(|t| child_paths.iter().position(|c| *c == t));
    let shares: Vec<f32> = match latest::<bc::ColumnShare>(blueprint, path, "ContainerBlueprint:col_shares") {
        Some(c) => c.iter().map(|s| s.0.0).collect(),
        None => latest::<bc::RowShare>(blueprint, path, "ContainerBlueprint:row_shares")
            .map(|r| r.iter().map(|s| s.0.0).collect())
            .unwrap_or_default(),
    };
    Item::Container {
        kind: format!("{:?}", kind[0]),
        name: name("ContainerBlueprint"),
        children: child_paths.iter().map(|c| item(blueprint, c)).collect(),
        active,
        shares,
    }
}

/// The layout of a blueprint, from the viewport's root container.
pub fn layout(blueprint: &Engine) -> Item {
    let root: Vec<rerun::blueprint::components::RootContainer> =
        latest(blueprint, "/viewport", "ViewportBlueprint:root_container").expect("the viewport has a root");
    let id = root[0].0.bytes.iter().map(|b| format!("{b:02x}")).collect::<String>();
    let id = format!("{}-{}-{}-{}-{}", &id[0..8], &id[8..12], &id[12..16], &id[16..20], &id[20..32]);
    item(blueprint, &format!("/container/{id}"))
}

/// The timeline the blueprint's time panel starts on.
pub fn timeline(blueprint: &Engine) -> Option<String> {
    latest::<rerun::blueprint::components::TimelineName>(blueprint, "/time_panel", "TimePanelBlueprint:timeline")
        .and_then(|t| t.first().map(|t| t.0.as_str().to_owned()))
}

pub fn entities(engine: &Engine) -> Vec<String> {
    engine.iter_entity_paths_sorted(&EntityPathFilter::all()).map(|p| p.to_string()).collect()
}

/// The component column `component` (e.g. `Scalars:scalars`) of `entity`, if stored.
pub fn column(engine: &Engine, entity: &str, component: &str) -> Option<ComponentColumnDescriptor> {
    let entity = EntityPath::from(entity);
    engine.schema().components.into_iter().find(|c| c.entity_path == entity && c.component.as_str() == component)
}

pub fn query(entity: &str, index: Option<&str>) -> QueryExpression {
    QueryExpression {
        view_contents: Some(ViewContentsSelector(BTreeMap::from([(EntityPath::from(entity), None)]))),
        filtered_index: index.map(|i| rerun::TimelineName::try_new(i).unwrap()),
        ..Default::default()
    }
}

/// Every row of `component` of `entity`, filtered on `index` (`None`: static data only),
/// deserialized as `C`.
pub fn rows<C: Loggable>(engine: &Engine, entity: &str, component: &str, index: Option<&str>) -> Vec<Vec<C>> {
    let mut handle = engine.query(query(entity, index));
    let pos = handle
        .selected_contents()
        .iter()
        .position(|(_, d)| matches!(d, ColumnDescriptor::Component(c) if c.component.as_str() == component))
        .unwrap_or_else(|| panic!("{entity} has no column {component}"));
    let mut out = Vec::new();
    while let Some(row) = handle.next_row() {
        let list = row[pos].as_list::<i32>();
        assert_eq!(list.len(), 1, "one row at a time");
        out.push(if list.is_null(0) { Vec::new() } else { C::from_arrow(list.value(0).as_ref()).unwrap() });
    }
    out
}

/// The values of timeline `timeline` for every row of `entity` filtered on it, as i64
/// (sequence number or nanoseconds).
pub fn index_values(engine: &Engine, entity: &str, timeline: &str) -> Vec<i64> {
    let mut handle = engine.query(query(entity, Some(timeline)));
    let pos = handle
        .selected_contents()
        .iter()
        .position(|(_, d)| matches!(d, ColumnDescriptor::Time(t) if t.timeline_name().as_str() == timeline))
        .unwrap_or_else(|| panic!("{entity} is not on timeline {timeline}"));
    let mut out = Vec::new();
    while let Some(row) = handle.next_row() {
        let a = &row[pos];
        let cast = rerun::dataframe::external::arrow::compute::cast(
            a,
            &rerun::dataframe::external::arrow::datatypes::DataType::Int64,
        )
        .unwrap();
        out.push(cast.as_primitive::<rerun::dataframe::external::arrow::datatypes::Int64Type>().value(0));
    }
    out
}

pub fn num_rows(engine: &Engine, entity: &str, index: &str) -> u64 {
    engine.query(query(entity, Some(index))).num_rows()
}

/// The values of an f64 tensor (how spectra are logged).
pub fn tensor_f64(t: &rerun::components::TensorData) -> Vec<f64> {
    match &t.0.buffer {
        rerun::datatypes::TensorBuffer::F64(b) => b.to_vec(),
        other => panic!("expected an f64 tensor, got {other:?}"),
    }
}
