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

/// The (class, origin) of every view of a blueprint, sorted.
pub fn views(blueprint: &Engine) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = entities(blueprint)
        .into_iter()
        .filter(|p| p.starts_with("/view/") && !p.ends_with("/ViewContents"))
        .map(|p| {
            let class: Vec<Vec<rerun::blueprint::components::ViewClass>> =
                rows(blueprint, &p, "ViewBlueprint:class_identifier", Some("blueprint"));
            let origin: Vec<Vec<rerun::blueprint::components::ViewOrigin>> =
                rows(blueprint, &p, "ViewBlueprint:space_origin", Some("blueprint"));
            (class[0][0].0.as_str().to_owned(), origin[0][0].0.to_string())
        })
        .collect();
    out.sort();
    out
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
