//! Calibration of the generated presets and the shared avatars.

use selftouch::calibrate::{calibrate_avatar, Calibration, FitSource};
use selftouch::skeleton::map_humanoid;
use selftouch::Avatar;

fn calibrate(avatar: &Avatar) -> Calibration {
    let map = map_humanoid(&avatar.skeleton, &avatar.humanoid_hints, None).unwrap();
    calibrate_avatar(avatar, &map).unwrap()
}

#[test]
fn print_summaries() {
    for p in selftouch::generate::PRESETS {
        let g = selftouch::generate::generate(&selftouch::generate::Morphology::preset(p).unwrap(), p).unwrap();
        let c = calibrate(&g.avatar);
        print!("{}", c.summary());
        assert_eq!(c.source, FitSource::Mesh);
    }
    let Some(dir) = selftouch::shared_data_dir() else { return };
    for f in std::fs::read_dir(dir.join("avatars")).unwrap() {
        let f = f.unwrap().path();
        if f.is_dir() { continue; }
        let a = selftouch::io::read_avatar_path(&f).unwrap();
        print!("{}", calibrate(&a).summary());
    }
}
