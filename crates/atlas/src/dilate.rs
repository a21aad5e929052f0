//! Gutter filling: texels that no chart covers take the mean of their covered
//! (or already filled) 8-neighbours, one ring per pass, so each gutter texel
//! copies the chart nearest to it; what is left after the passes gets the
//! mean of the covered texels. Mip levels a viewer builds then never pull in
//! black.

/// Fills the uncovered texels of a `size × size` row-major page in place.
/// `passes` rings are grown from the covered texels (use at least the gutter
/// width); the rest gets the mean of the covered values (0 if none).
pub fn dilate(values: &mut [f32], covered: &[bool], size: u32, passes: u32) {
    let s = size as usize;
    assert_eq!(values.len(), s * s, "dilate: values must be size × size");
    assert_eq!(covered.len(), s * s, "dilate: coverage must be size × size");
    let mut filled = covered.to_vec();
    let mut frontier: Vec<(usize, f32)> = Vec::new();
    for _ in 0..passes {
        frontier.clear();
        for y in 0..s {
            for x in 0..s {
                let i = y * s + x;
                if filled[i] {
                    continue;
                }
                let (mut sum, mut n) = (0.0f32, 0u32);
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= s as i64 || ny >= s as i64
                        {
                            continue;
                        }
                        let j = ny as usize * s + nx as usize;
                        if filled[j] {
                            sum += values[j];
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    frontier.push((i, sum / n as f32));
                }
            }
        }
        if frontier.is_empty() {
            break;
        }
        for &(i, v) in &frontier {
            values[i] = v;
            filled[i] = true;
        }
    }
    // the rest: the mean of the covered texels
    let (sum, n) = values
        .iter()
        .zip(covered)
        .filter(|(_, &c)| c)
        .fold((0.0f64, 0u64), |(s, n), (v, _)| (s + *v as f64, n + 1));
    let mean = if n > 0 { (sum / n as f64) as f32 } else { 0.0 };
    for (v, f) in values.iter_mut().zip(&filled) {
        if !f {
            *v = mean;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gutter_copies_the_nearest_chart() {
        // two covered columns 0 and 7 of an 8×8 page, values 1 and 5
        let s = 8;
        let mut v = vec![0.0; 64];
        let mut c = vec![false; 64];
        for y in 0..s {
            v[y * s] = 1.0;
            c[y * s] = true;
            v[y * s + 7] = 5.0;
            c[y * s + 7] = true;
        }
        dilate(&mut v, &c, 8, 3);
        for y in 0..s {
            assert_eq!(&v[y * s..y * s + 8], &[1.0, 1.0, 1.0, 1.0, 5.0, 5.0, 5.0, 5.0]);
        }
    }
}
