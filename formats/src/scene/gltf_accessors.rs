//! Bounds and types of a glTF accessor, checked before `gltf` reads it (glTF 2.0 §3.6.2
//! "Accessors": the last element ends at `byteOffset + byteStride·(count − 1) + elementSize`
//! within its buffer view, the view within its buffer). `gltf`'s reader returns `None` for an
//! accessor past the end of its buffer — which the loader could only report as a missing
//! attribute, and which made a short NORMAL or index accessor silently absent — and computes
//! those offsets unchecked; this says which accessor needs how many bytes of which buffer.

use gltf::accessor::{DataType, Dimensions};

/// Checks that `accessor` (the `role` of a primitive, e.g. `POSITION`) has one of the `allowed`
/// element types and lies within its buffer view and buffer; `buffers` are the loaded buffers
/// and `buffer_name` names buffer i in messages.
pub(super) fn check(
    accessor: &gltf::Accessor<'_>,
    role: &str,
    allowed: &[(DataType, Dimensions)],
    buffers: &[gltf::buffer::Data],
    buffer_name: &dyn Fn(usize) -> String,
) -> Result<(), String> {
    let what = format!("{role} (accessor {})", accessor.index());
    let kind = (accessor.data_type(), accessor.dimensions());
    if !allowed.contains(&kind) {
        let expected: Vec<String> = allowed.iter().map(|(t, d)| format!("{d:?} of {t:?}")).collect();
        return Err(format!("{what} holds {:?} of {:?}, expected {}", kind.1, kind.0, expected.join(" or ")));
    }
    let count = accessor.count();
    if count == 0 {
        return Err(format!("{what} has count 0 (glTF requires at least 1)"));
    }
    let element = accessor.size();
    match (accessor.sparse(), accessor.view()) {
        (None, None) => return Err(format!("{what} has no bufferView (all-zero accessors are not supported)")),
        (_, Some(view)) => check_range(&what, &view, accessor.offset(), count, element, buffers, buffer_name)?,
        (Some(_), None) => {}
    }
    if let Some(sparse) = accessor.sparse() {
        let (n, indices, values) = (sparse.count(), sparse.indices(), sparse.values());
        if n == 0 || n > count {
            return Err(format!("{what}: sparse count {n} is not in 1..={count}"));
        }
        let what_indices = format!("{what} sparse indices");
        check_range(
            &what_indices,
            &indices.view(),
            indices.offset(),
            n,
            indices.index_type().size(),
            buffers,
            buffer_name,
        )?;
        check_range(
            &format!("{what} sparse values"),
            &values.view(),
            values.offset(),
            n,
            element,
            buffers,
            buffer_name,
        )?;
    }
    Ok(())
}

/// `count` elements of `element` bytes from `offset` into `view` (at its stride).
fn check_range(
    what: &str,
    view: &gltf::buffer::View<'_>,
    offset: usize,
    count: usize,
    element: usize,
    buffers: &[gltf::buffer::Data],
    buffer_name: &dyn Fn(usize) -> String,
) -> Result<(), String> {
    let stride = view.stride().unwrap_or(element);
    if stride < element {
        return Err(format!(
            "{what}: buffer view {} has byteStride {stride}, less than the {element}-byte element",
            view.index()
        ));
    }
    // In u128: a count or offset near usize::MAX must be refused, not wrap.
    let needed = offset as u128 + stride as u128 * (count as u128 - 1) + element as u128;
    if needed > view.length() as u128 {
        return Err(format!(
            "{what} needs {needed} bytes of buffer view {} ({count} elements of {element} bytes from byte {offset}), \
             but the view is {} bytes",
            view.index(),
            view.length()
        ));
    }
    let b = view.buffer().index();
    let buffer_len = buffers.get(b).map_or(0, |d| d.len());
    let in_buffer = view.offset() as u128 + needed;
    if in_buffer > buffer_len as u128 {
        return Err(format!(
            "{what} needs {in_buffer} bytes of buffer {b} ({}), but the buffer is {buffer_len} bytes",
            buffer_name(b)
        ));
    }
    let end = view.offset() as u128 + view.length() as u128;
    if end > buffer_len as u128 {
        return Err(format!(
            "{what}: buffer view {} spans bytes {}..{end} of buffer {b} ({}), but the buffer is {buffer_len} bytes",
            view.index(),
            view.offset(),
            buffer_name(b)
        ));
    }
    Ok(())
}
